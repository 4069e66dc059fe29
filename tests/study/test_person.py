"""``empc study run --participant``: the whole protocol of a person, answered over the tablet's
own WebSocket as the page would (loopback only), the operator's terminal told each part."""

from __future__ import annotations

import io
import json
import threading
import time

import pytest

pytest.importorskip("starlette")
pytest.importorskip("websockets")

from empc_core.study.runs import run_person  # noqa: E402
from empc_core.study.schema import load_study  # noqa: E402

from .test_protocol import SHORT, _check_complete  # noqa: E402


def _answer_for(view):
    if view["phase"] == "form":
        f = view["form"]
        value = {"level": f.get("start"), "scale21": f.get("start"), "rating": 4, "yes_no": True, "ready": True,
                 "text": "It was fine.", "choice": (f.get("options") or [None])[-1]}[f["kind"]]
        return f["number"], value
    if view["phase"] == "question":
        q = view["question"]
        if q["form"] == "choice":
            return q["number"], q["options"][0]
        if q["form"] == "yes_no":
            return q["number"], True
        w, h = q["size"]
        value = {"points": [[w / 2, h / 2]] * (q["points"] or 1)}
        if q["angle"]:
            value["angle"] = 0.0
        return q["number"], value
    return None


@pytest.mark.timeout(600)
@pytest.mark.realtime
def test_a_person_runs_the_whole_protocol_over_the_tablet(tmp_path):
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    from empc_core.study import runs

    out = io.StringIO()
    tablets = []
    real_tablet = runs.TabletAgent

    class Spy(real_tablet):
        def __init__(self, tablet):
            tablets.append(tablet)
            super().__init__(tablet)

    runs.TabletAgent = Spy
    # A person's runs move the arm in real time (the tablet follows them live); this test is about
    # the protocol, not the arm's pace, so the arm plays 50 times faster (the same motions, steps,
    # answers and files: the speed only sets how long each motion is played for).
    study_file = tmp_path / "short_study.yaml"
    study_file.write_text(SHORT.read_text(encoding="utf-8").replace(
        "run:\n", "run:\n  driver: {name: simulated, options: {speed: 50}}\n", 1), encoding="utf-8")
    study = load_study(study_file)
    assert study.base_run(str(study_file)).driver.options == {"speed": 50}
    out_dir = tmp_path / "out"
    done = {}
    def protocol():
        try:
            done["info"] = run_person(study, study_file, out_dir, "P01", port=0, out_stream=out, qr=False)
        except BaseException as exc:  # (named in the failure below)
            done["error"] = exc
            raise

    thread = threading.Thread(target=protocol, daemon=True)
    try:
        thread.start()
        deadline = time.monotonic() + 20
        while not tablets and time.monotonic() < deadline:
            time.sleep(0.05)
        tablet = tablets[0]
        port = tablet.server.port
        answered = set()
        with connect(f"ws://127.0.0.1:{port}/ws?t={tablet.token}", origin=f"http://127.0.0.1:{port}",
                     open_timeout=10) as ws:
            deadline = time.monotonic() + 120
            pinged = 0.0
            last, seen = None, []
            while time.monotonic() < deadline:
                # the page's heartbeat (a silent link is a lost one); once the protocol has ended
                # it closes its tablet, maybe between two reads: its last view is then still to be
                # read below, and a link closed before that view fails the test there
                if pinged is not None and time.monotonic() - pinged > 0.3:
                    try:
                        ws.send('{"type":"ping"}')
                        pinged = time.monotonic()
                    except ConnectionClosed:
                        pinged = None
                try:
                    message = json.loads(ws.recv(timeout=0.3))
                except TimeoutError:
                    continue
                except ConnectionClosed as exc:  # before "That's everything": say where the protocol was
                    thread.join(10)
                    raise AssertionError(f"the tablet closed ({exc}) after the view {last!r}; the protocol "
                                         f"{done.get('error')!r}; views {seen[-8:]!r}; answered {sorted(answered)}; it printed:\n{out.getvalue()[-1500:]}") from exc
                if message.get("type") != "view":
                    continue
                last = {k: message.get(k) for k in ("phase", "status", "form", "question")}
                seen.append((message["phase"], (message.get("status") or {}).get("text"),
                             (message.get("form") or {}).get("number")))
                if message["phase"] == "done" and message["status"]["text"].startswith("That's everything"):
                    break
                reply = _answer_for(message)
                if reply and reply[0] not in answered:
                    answered.add(reply[0])
                    ws.send(json.dumps({"type": "answer", "number": reply[0], "value": reply[1]}))
    finally:
        runs.TabletAgent = real_tablet
        thread.join(30)
    assert not thread.is_alive() and done["info"]["participant"] == "P01"
    text = out.getvalue()
    assert f"tablet:  http://127.0.0.1:{port}/?t=" in text
    assert "P01: part 1 of 8: calibration" in text and "P01: done" in text
    assert ("P01: enrolment number 0: WorkloadAware then E-MPC, domain.options.plate = thanksgiving; place 1 of 4 "
            "in complete block 1") in text  # the operator sees the assignment and the block
    folder = out_dir / "P01"
    post = json.loads((folder / "post-paper_post_study.json").read_text())
    order = json.loads((folder / "participant.json").read_text())["order"]
    assert post["answers"] == {"preferred": order[1], "comments": "It was fine."}  # "Method 2" is the second tried
    q = json.loads((folder / f"questionnaire-1-{order[0]}-paper_post_method.json").read_text())
    assert q["answers"]["engagement_tracking"] == 4 and q["answers"]["workload_acceptable"] is True
    # the robot's own questions were answered on the same tablet
    log = [json.loads(x) for x in (folder / f"run-1-{order[0]}.jsonl").read_text().splitlines()]
    assert all(e["source"] == "tablet" for e in log if e["event"] == "answer" and e["answered"])
    events = [json.loads(x) for x in (folder / "protocol.jsonl").read_text().splitlines()]
    assert [e["part"] for e in events if e["event"] == "part_done"][-1] == "post:paper_post_study"
    _ = _check_complete  # (the simulated comparison does not apply: a person answered)


def test_the_operators_monitor_shows_where_the_protocol_is():
    pytest.importorskip("viser")
    from empc_core.viz.monitor import MonitorObserver

    monitor = MonitorObserver()
    assert "Protocol" not in monitor._status_text()
    monitor.set_protocol("P07, part 3 of 8: run:1:E-MPC")
    assert monitor._status_text().startswith("**Protocol:** P07, part 3 of 8: run:1:E-MPC\n\n")
