"""`empc run --mcap`: the live recording equals the export of its log; a killed one holds every
flushed step, and `empc export` rebuilds it whole from the log, equal to the export of the same
run left to finish."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from empc_core.cli import main

sys.path.insert(0, str(Path(__file__).resolve().parent))  # export_helpers, beside this file
from export_helpers import mcap_metadata, read_mcap, small_session  # noqa: E402

pytest.importorskip("mcap")
ROOT = Path(__file__).resolve().parents[2]


def feeding_config(tmp_path: Path, steps: int) -> Path:
    cfg = yaml.safe_load((ROOT / "configs" / "feeding.yaml").read_text(encoding="utf-8"))
    cfg["task"] = {"steps": steps}
    path = tmp_path / "feeding.yaml"
    path.write_text(yaml.safe_dump(cfg), encoding="utf-8")
    return path


def stream_messages(path: Path) -> list[tuple[str, int, bytes]]:
    """The messages of an MCAP file read front to back, as far as it is whole (a recording cut
    by a kill has no summary): (topic, log time, data)."""
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader

    channels: dict[int, str] = {}
    out = []
    with path.open("rb") as fh:
        try:
            for record in StreamReader(fh, emit_chunks=False).records:
                if isinstance(record, Channel):
                    channels[record.id] = record.topic
                elif isinstance(record, Message):
                    out.append((channels[record.channel_id], record.log_time, record.data))
        except Exception:  # the end a kill cut: what came before it is all there is
            pass
    return out


def as_tuples(messages) -> list[tuple[str, int, bytes]]:
    return [(m["topic"], m["log_time"], json.dumps(m["data"], ensure_ascii=False, separators=(",", ":")).encode())
            for m in messages]


def without_clock(messages) -> list[tuple[str, str]]:
    """Each message without what the wall clock and the run's id put in it."""

    def strip(value):
        if isinstance(value, dict):
            return {k: strip(v) for k, v in value.items() if k not in ("run_id", "logged_at", "timestamp", "stamp",
                                                                       "shift_s")}
        if isinstance(value, list):
            return [strip(v) for v in value]
        return value

    return [(m["topic"], json.dumps(strip(m["data"]), sort_keys=True)) for m in messages]


@pytest.mark.slow
def test_the_live_recording_is_the_export_of_its_log(tmp_path, capsys):
    log, live = tmp_path / "run.jsonl", tmp_path / "live.mcap"
    assert main(["run", str(ROOT / "configs" / "feeding.yaml"), "--log", str(log), "--mcap", str(live),
                 "--pictures", "--quiet"]) == 0
    assert main(["export", str(log), "--to", str(tmp_path / "export.mcap")]) == 0
    assert capsys.readouterr().err == ""
    recorded, exported = read_mcap(live), read_mcap(tmp_path / "export.mcap")
    assert recorded == exported and len(recorded) > 1000
    assert mcap_metadata(live) == mcap_metadata(tmp_path / "export.mcap")
    # a second run appended to the same log is its session 2, in a recording of its own
    live2 = tmp_path / "live2.mcap"
    assert main(["run", str(ROOT / "configs" / "feeding.yaml"), "--log", str(log), "--mcap", str(live2),
                 "--quiet", "--seed", "2"]) == 0
    assert main(["export", str(log), "--to", str(tmp_path / "second.mcap"), "--session", "2"]) == 0
    capsys.readouterr()
    assert read_mcap(live2) == read_mcap(tmp_path / "second.mcap")
    assert {m["data"]["session"] for m in read_mcap(live2) if "session" in m["data"]} == {2}


def test_every_step_is_on_disk_once_the_step_ends(tmp_path):
    """The recorder, fed by the log, finishes a chunk at each step_end: before it is closed, the
    file holds every message up to that step (a hand-made session, far below a chunk's 1 MB)."""
    from empc_core.export import LiveRecorder
    from empc_core.observers import JsonlLog, JsonlLogOptions

    log = JsonlLog(JsonlLogOptions(path=tmp_path / "run.jsonl"))
    recorder = LiveRecorder(tmp_path / "live.mcap", log, stream=sys.stderr)
    written = 0
    for event in small_session():
        log.on_event({k: v for k, v in event.items() if k != "logged_at"})
        if event["event"] == "step_end":
            on_disk = stream_messages(tmp_path / "live.mcap")
            written = recorder.recording.messages
            assert len(on_disk) == written and on_disk[-1][0] == "/workload"
            assert sum(topic == "/events/step_end" for topic, _, _ in on_disk) == event["t"]
    recorder.close()
    log.close()
    assert written == recorder.recording.messages - 1  # the session_end after the last step
    assert main(["export", str(tmp_path / "run.jsonl"), "--to", str(tmp_path / "export.mcap")]) == 0
    assert read_mcap(tmp_path / "live.mcap") == read_mcap(tmp_path / "export.mcap")


def test_mcap_and_pictures_need_the_log_and_a_new_file(tmp_path, capsys):
    cfg = str(ROOT / "configs" / "feeding.yaml")
    for flags in (["--mcap", str(tmp_path / "a.mcap")], ["--pictures"]):
        assert main(["run", cfg, *flags]) == 2
        assert f"error: {flags[0]} needs --log PATH" in capsys.readouterr().err
    (tmp_path / "old.mcap").write_bytes(b"mine")
    assert main(["run", cfg, "--log", str(tmp_path / "l.jsonl"), "--mcap", str(tmp_path / "old.mcap")]) == 2
    assert "old.mcap: exists; remove it or give another file" in capsys.readouterr().err
    assert (tmp_path / "old.mcap").read_bytes() == b"mine" and not (tmp_path / "l.jsonl").exists()


@pytest.mark.subprocess
def test_a_killed_recording_is_rebuilt_from_its_log_equal_to_the_uninterrupted_run(tmp_path, capsys):
    # 12 steps: the kill comes after the fifth, with seven still to run (asserted below), and the
    # same run left to finish is half as long as at 24; what the recording holds up to a kill
    # does not depend on how many steps follow it
    config = feeding_config(tmp_path, steps=12)
    log, live = tmp_path / "killed.jsonl", tmp_path / "killed.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "empc_core.cli", "run", str(config), "--log", str(log),
                             "--mcap", str(live), "--pictures", "--quiet"], cwd=tmp_path,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 300
    while proc.poll() is None and time.monotonic() < deadline:
        if log.exists() and log.read_bytes().count(b'"event": "step_end"') >= 5:
            break
        time.sleep(0.002)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(60)
    assert proc.returncode == -signal.SIGKILL, "the run finished before it could be killed"
    # What the recording holds up to the kill is the log's export, message for message.
    code = main(["export", str(log), "--to", str(tmp_path / "rebuilt.mcap")])
    err = capsys.readouterr().err
    assert code == 0 and f"session 1 (from line 1) is unfinished" in err and str(log) in err
    rebuilt = read_mcap(tmp_path / "rebuilt.mcap")
    partial = stream_messages(live)
    assert partial == as_tuples(rebuilt)[: len(partial)]
    logged_steps = log.read_bytes().count(b'"event": "step_end"')
    assert sum(topic == "/events/step_end" for topic, _, _ in partial) >= logged_steps - 1 >= 4
    # `empc export --force` puts the whole session where the recording was
    assert main(["export", str(log), "--to", str(live), "--force"]) == 0
    capsys.readouterr()
    assert read_mcap(live) == rebuilt
    assert mcap_metadata(live)["empc"]["unfinished_sessions"] == "1"
    # The same run left to finish: its export begins with every message of the rebuilt one.
    full_log = tmp_path / "full.jsonl"
    assert main(["run", str(config), "--log", str(full_log), "--pictures", "--quiet"]) == 0
    assert main(["export", str(full_log), "--to", str(tmp_path / "full.mcap")]) == 0
    capsys.readouterr()
    full = read_mcap(tmp_path / "full.mcap")
    cut = without_clock(rebuilt)
    assert len(full) > len(cut) > 0 and without_clock(full)[: len(cut)] == cut
