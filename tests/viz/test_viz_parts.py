"""The parts of the monitor that need no browser: curves, state, text, marks, pacing, and the
monitor's queueing (the tablet's rules are in ``test_tablet.py``)."""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # ui_harness, beside this file

from ui_harness import logged_run, monitor_on_simulated_driver, read_log  # noqa: E402

from empc_core.viz.curves import CurveBuffer, decision_x  # noqa: E402
from empc_core.viz.explain import decision_markdown, status_markdown  # noqa: E402
from empc_core.pictures.marks import blank_canvas, draw_marks  # noqa: E402
from empc_core.viz.pacing import Pacer, RunStopped  # noqa: E402
from empc_core.logged import Trajectory  # noqa: E402
from empc_core.viz.state import MonitorState  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def decision(t, attempt=0, g=0.2, w=0.1, query=None, **extra):
    return {"event": "decision", "t": t, "attempt": attempt, "skill": "look", "confidence": 1.0, "query": query,
            "forced": False, "g_des": 0.5, "tau_w": 0.5, "engagement_before": g, "workload_before": w, **extra}


# ---------------------------------------------------------------- curves and state


def test_decisions_of_a_step_stay_inside_its_first_half():
    xs = [decision_x(3, r) for r in range(6)]
    assert xs[0] == 3 and all(a < b for a, b in zip(xs, xs[1:])) and xs[-1] < 3.5


def test_curve_buffer_samples_decisions_and_step_ends_with_markers_per_query_type():
    c = CurveBuffer()
    c.apply({"event": "session_start", "queries": ["mcq", "draw"]})
    c.apply(decision(1, g=0.1, w=0.0))
    c.apply({"event": "query", "query": "draw"})
    c.apply({"event": "step_end", "t": 1, "engagement": 0.4, "workload": 1.7, "g_des": 0.5, "tau_w": 0.5})
    x, g, g_des, w, tau_w, mcq, draw = c.arrays()
    assert x.tolist() == [1.0, 1.9] and g.tolist() == [0.1, 0.4]
    assert len(set(x.tolist())) == len(x)  # no two samples share an x: every marker is drawn at once
    assert w.tolist() == [0.0, 1.0]  # clipped as recorded
    assert np.isnan(mcq).all() and draw[0] == 0.1 and np.isnan(draw[1])
    assert {len(a) for a in c.arrays()} == {2}


def test_trajectory_from_info_interpolates_and_rejects_malformed_payloads():
    traj = Trajectory.from_info({"trajectory": {"times": [1.0, 2.0, 3.0], "positions": [[0, 0], [1, 2], [1, 4]]}})
    assert traj.duration == 2.0
    assert traj.at(0.5).tolist() == [0.5, 1.0] and traj.at(9).tolist() == [1.0, 4.0]
    for bad in (None, {}, {"trajectory": {"times": [0, 0], "positions": [[0], [1]]}},
                {"trajectory": {"times": [0, 1], "positions": [[0]]}}, {"trajectory": {"times": "x"}}):
        assert Trajectory.from_info(bad) is None


def test_state_and_text_follow_a_logged_session(tmp_path):
    log = tmp_path / "run.jsonl"
    logged_run(log)
    state = MonitorState()
    for event in read_log(log):
        state.apply(event)
    assert state.finished and state.steps == 4 and state.t == 4
    assert state.trajectory is not None and state.trajectory_serial == 4
    text = status_markdown(state)
    assert "**Step 4 / 4**" in text and "finished" in text
    forced = next(e for e in read_log(log) if e["event"] == "decision" and e["forced"])
    explained = decision_markdown(forced)
    assert "ask `draw_point`" in explained and "**forced**" in explained
    assert explained.count("\n| ") == len(forced["explanation"]["planned"]) + 1  # header + one row per step
    assert f"{forced['explanation']['cost']:.4f}" in explained


def test_a_stop_is_shown_with_its_reason_and_the_live_runs_own_words_win():
    # before Start the watchdog holds the run, with a reason: the operator reads it, not just who
    state = MonitorState()
    state.apply({"event": "session_start", "T": 6, "queries": ["mcq"], "g_des": 0.5, "tau_w": 0.5, "domain": "d",
                 "policy": "p"})
    state.apply({"event": "stop", "source": "watchdog", "reason": "waiting for the person to press Start on the tablet"})
    assert "**stopped** by the watchdog: waiting for the person to press Start on the tablet" in status_markdown(state)
    # the live monitor's words (the control's reason and what Continue does) are the ones shown
    live = status_markdown(state, "**stopped** by the watchdog: waiting for Start (Continue resumes)")
    assert "**stopped** by the watchdog: waiting for Start (Continue resumes)" in live
    state.apply({"event": "continue", "source": "tablet"})
    assert "stopped" not in status_markdown(state) and state.stop_reason == ""


def test_decision_text_without_an_explanation():
    assert "no plan to explain" in decision_markdown(decision(2, query="mcq"))
    assert decision_markdown(None) == "No decision yet."


# ---------------------------------------------------------------- the drawing surface


def test_marks_are_drawn_at_the_points_and_along_the_angle():
    base = blank_canvas(100, 200)
    out = draw_marks(base, [[50.0, 50.0]], angle=0.0)
    assert out.shape == base.shape and (base == blank_canvas(100, 200)).all()
    assert (out[49, 49] != base[49, 49]).any()  # the disc
    assert (out[49, 75] != base[49, 75]).any() and (out[20, 50] == base[20, 50]).all()  # a horizontal line
    assert (draw_marks(base, []) == base).all()


# ---------------------------------------------------------------- pacing


def test_pacer_spaces_steps_pauses_and_stops():
    pacer = Pacer(speed=20.0)
    start = time.monotonic()
    for _ in range(4):
        pacer.after_step()
    assert time.monotonic() - start >= 3 / 20 - 0.01
    pacer.pause()
    released = threading.Event()

    def session():
        pacer.before_decision()
        released.set()

    thread = threading.Thread(target=session)
    thread.start()
    deadline = time.monotonic() + 10
    while not pacer.waiting and time.monotonic() < deadline:  # the session thread is held there
        time.sleep(0.005)
    assert pacer.waiting == 1 and not released.is_set()
    pacer.resume()
    assert released.wait(2.0)
    thread.join()
    pacer.stop()
    with pytest.raises(RunStopped):
        pacer.before_decision()


# ---------------------------------------------------------------- the monitor


def test_monitor_queues_events_and_redraws_at_most_at_its_rate():
    from empc_core.viz.monitor import MonitorObserver, MonitorOptions

    monitor = MonitorObserver(MonitorOptions(port=0, rate_hz=10.0))
    monitor.start()
    try:
        monitor.on_event({"event": "session_start", "T": 2000, "queries": ["mcq"], "g_des": 0.5, "tau_w": 0.5,
                          "domain": "d", "policy": "p"})
        start = time.monotonic()
        for t in range(1, 2001):
            monitor.on_event(decision(t))
            monitor.on_event({"event": "step_end", "t": t, "engagement": 0.3, "workload": 0.1, "g_des": 0.5,
                              "tau_w": 0.5})
        queued_frames = monitor.frames
        assert monitor.flush(10.0)
        elapsed = time.monotonic() - start
    finally:
        monitor.close()
    # 4000 events in far fewer frames: a burst of events is drawn once, never event by event
    assert queued_frames < 4000 and monitor.frames < 400
    assert monitor.state.t == 2000 and len(monitor.state.curves) == 4000
    assert monitor.frames <= elapsed * 10.0 + 2


def test_the_monitor_offers_no_continue_over_the_final_stop_of_a_run_that_ended_early():
    from empc_core.run_control import RunControl
    from empc_core.viz.monitor import MonitorObserver, MonitorOptions

    control = RunControl()
    monitor = MonitorObserver(MonitorOptions(port=0, rate_hz=50.0))
    monitor.bind(None, control=control)
    monitor.start()

    def drawn(label, disabled):  # (a press reaches the drawing thread as a wake, not as a queued event)
        deadline = time.monotonic() + 5.0
        while (button.label, button.disabled) != (label, disabled) and time.monotonic() < deadline:
            time.sleep(0.01)
        return button.label, button.disabled

    try:
        monitor.on_event({"event": "session_start", "T": 3, "queries": ["mcq"], "g_des": 0.5, "tau_w": 0.5,
                          "domain": "d", "policy": "p"})
        button = monitor._stop_button
        control.stop("tablet")  # an ordinary Stop: Continue resumes
        assert drawn("Continue", False) == ("Continue", False)
        assert "(Continue resumes)" in monitor._status_text()
        control.resume("monitor")
        assert drawn("Stop", False) == ("Stop", False)
        control.stop("error", "an error: ValueError: bad", final=True)  # the session's stop at an early end
        assert drawn("Continue", True) == ("Continue", True)
        assert "stopped** by the error: an error: ValueError: bad (the run has ended; nothing moves until a new " \
               "run starts)" in monitor._status_text()
        control.release("error")  # the session's next run starts: no listener hears it, the next frame draws it
        monitor._wake()
        assert drawn("Stop", False) == ("Stop", False)
    finally:
        monitor.close()


@pytest.mark.subprocess
def test_the_core_imports_without_viser():
    code = ("import sys; sys.modules['viser'] = None\n"
            "import empc_core.builtins, empc_core.viz, empc_core.cli\n"
            "from empc_core.viz.server import require_viser, UiUnavailableError\n"
            "try:\n    require_viser()\nexcept UiUnavailableError as e:\n    print(e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert "pip install 'empc[ui]'" in out.stdout


# ---------------------------------------------------------------- replay


def test_replay_splits_sessions_and_cuts_at_step_ends(tmp_path):
    from empc_core.errors import ConfigError
    from empc_core.viz.replay import read_sessions, step_cuts

    log = tmp_path / "run.jsonl"
    for seed in (0, 1):
        logged_run(log, seed=seed)
    sessions = read_sessions(log)
    assert [s[0]["seed"] for s in sessions] == [0, 1]
    cuts = step_cuts(sessions[1])
    assert len(cuts) == 5 and cuts[-1] == len(sessions[1])
    assert sessions[1][cuts[1] - 1]["event"] == "step_end" and sessions[1][cuts[0]]["event"] == "decision"
    (tmp_path / "bad.jsonl").write_text('{"event": "session_start"}\nnot json\n[1]\n', encoding="utf-8")
    said: list[str] = []
    assert read_sessions(tmp_path / "bad.jsonl", said.append) == [[{"event": "session_start"}]]
    assert said == [f"{tmp_path / 'bad.jsonl'}:2: not a complete JSON event (cut by a crash?); skipped",
                    f"{tmp_path / 'bad.jsonl'}:3: not an event (a JSON object with an \"event\" key); skipped",
                    f"{tmp_path / 'bad.jsonl'}: session 1 is incomplete: it stops after step 0 "
                    "(no session_end; the run did not finish)"]
    (tmp_path / "empty.jsonl").write_text("not json\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="empty.jsonl: the log holds no session"):
        read_sessions(tmp_path / "empty.jsonl", said.append)


def test_replay_without_ui_prints_the_table_and_metrics(tmp_path, capsys):
    # the commands in this process (their printing through the CLI's main, as `empc` runs it);
    # tests/test_cli_input.py runs run and replay as processes of their own
    from empc_core.cli import main

    log = tmp_path / "run.jsonl"
    assert main(["run", str(ROOT / "configs/feeding.yaml"), "--quiet", "--log", str(log), "--seed", "4"]) == 0
    capsys.readouterr()
    assert main(["replay", str(log)]) == 0
    out = capsys.readouterr().out
    assert out.count("step end") == 10 and "Satisfaction" in out
    assert main(["replay", str(log), "--session", "2"]) == 2
    assert "the log holds sessions 1 to 1" in capsys.readouterr().err


def test_scene_objects_are_drawn_as_given_and_a_bad_one_is_refused():
    from empc_core.viz.monitor import add_scene_object

    class Scene:  # records what the monitor asks viser's scene to draw
        def __init__(self):
            self.calls = []

        def __getattr__(self, method):
            return lambda name, **kw: self.calls.append((method, name, kw))

    scene = Scene()
    add_scene_object(scene, "/s/plate", {"shape": "cylinder", "radius": 0.13, "height": 0.01,
                                          "position": [0.45, 0, 0.015], "color": [245, 245, 240]})
    add_scene_object(scene, "/s/bean", {"shape": "box", "dimensions": [0.06, 0.01, 0.02], "yaw": 0.5,
                                         "position": [0.4, 0.05, 0.03]})
    add_scene_object(scene, "/s/grape", {"shape": "sphere", "radius": 0.01, "position": [0.5, 0, 0.03]})
    (m1, n1, plate), (m2, n2, bean), (m3, n3, grape) = scene.calls
    assert (m1, n1) == ("add_cylinder", "/s/plate") and plate["radius"] == 0.13 and plate["height"] == 0.01
    assert plate["position"] == (0.45, 0.0, 0.015) and plate["color"] == (245, 245, 240)
    assert plate["wxyz"] == pytest.approx((1.0, 0.0, 0.0, 0.0))
    assert (m2, n2) == ("add_box", "/s/bean") and bean["dimensions"] == (0.06, 0.01, 0.02)
    assert bean["wxyz"] == pytest.approx((np.cos(0.25), 0.0, 0.0, np.sin(0.25)))  # yaw 0.5 rad about z
    assert bean["color"] == (200, 200, 200)  # the default grey
    assert (m3, n3) == ("add_icosphere", "/s/grape") and grape["radius"] == 0.01
    with pytest.raises(ValueError, match="'cone' is not one of box, cylinder, sphere"):
        add_scene_object(scene, "/s/x", {"shape": "cone", "position": [0, 0, 0]})
    with pytest.raises(KeyError):
        add_scene_object(scene, "/s/y", {"shape": "box", "position": [0, 0, 0]})  # no dimensions
    assert len(scene.calls) == 3


def test_the_monitor_draws_the_arm_from_the_drivers_joint_states_and_replays_nothing_after_them():
    from empc_core.drivers import Motion
    from empc_core.robots import plan_joint_motion
    from empc_core.robots.kinova_gen3 import HOME

    with monitor_on_simulated_driver() as (chain, monitor, driver):
        goal = np.array(HOME) + [0.4, 0, 0, 0, 0, 0, 0]
        motion = Motion("poke", chain.joint_names, (("act", plan_joint_motion(chain, HOME, goal, dt=0.02)),))
        poses = []
        done = threading.Event()

        def watch():
            while not done.is_set():
                if monitor._arm is not None:
                    poses.append(float(monitor._arm.q[0]))
                time.sleep(0.02)

        threading.Thread(target=watch, daemon=True).start()
        outcome = driver.run(motion)
        time.sleep(0.3)
        done.set()
        assert outcome.done
        assert np.allclose(monitor._arm.q, goal, atol=1e-6)  # the last state the driver streamed
        inside = [q for q in poses if HOME[0] + 0.01 < q < goal[0] - 0.01]
        assert inside, "the arm was drawn while it moved, not only at its end"
        # a trajectory logged after the live motion is not replayed over it
        monitor.on_event({"event": "attempt", "t": 1, "attempt": 0, "success": True,
                          "info": {"trajectory": {"times": [0.0, 1.0], "positions": [list(HOME), list(HOME)]}}})
        assert monitor.flush(5.0)
        time.sleep(0.3)
        assert np.allclose(monitor._arm.q, goal, atol=1e-6)
