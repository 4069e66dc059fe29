"""A plugin adds an interaction type of its own, with no edit of the core: shared control, the
person nudges where the fork goes in (tests/shared_control_plugin, loaded through the ``empc``
entry-point group as any installed plugin is). Its question shows its own content on the
tablet, its answer moves the coming attempt's contact point, and the log says so."""

from __future__ import annotations

import importlib.metadata as md
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from empc_core import plugins
from empc_core.config import parse_run_config
from empc_core.control.policy import Decision, DecisionState, Policy
from empc_core.observers import JsonlLog, JsonlLogOptions
from empc_core.runner import build_session
from empc_core.viz.replay import read_sessions

pytest.importorskip("starlette")
pytest.importorskip("uvicorn")

HERE = Path(__file__).resolve().parent


@pytest.fixture
def registry(monkeypatch):
    """The registry as the plugin's entry point makes it (built-ins, the installed plugins, it)."""
    monkeypatch.syspath_prepend(str(HERE / "shared_control_plugin"))
    eps = [*md.entry_points(group="empc"), md.EntryPoint("shared_control", "empc_shared_control", "empc")]
    reg = plugins.Registry()
    plugins._load(reg, eps)
    monkeypatch.setattr(plugins, "_REGISTRY", reg)
    yield reg
    plugins.reset_registry()


class NudgeFirst(Policy):
    """Asks ``nudge`` before the first attempt of step 1 and nothing else (the drawing when forced)."""

    name = "NudgeFirst"

    def decide(self, state: DecisionState) -> Decision:
        if state.forced:
            return Decision(state.task_assistive()[0], forced=True)
        return Decision(state.queries.get("nudge") if (state.t, state.attempt) == (1, 0) else None)


def _run(tmp_path: Path, choice: str) -> tuple[list[dict], dict]:
    log = tmp_path / f"{choice}.jsonl"
    cfg = parse_run_config({"domain": {"name": "feeding_shared", "options": {"model": "embodied"}},
                            "responder": {"name": "tablet", "options": {"port": 0}},
                            "task": {"steps": 2, "max_retries": 0}, "seed": 3,
                            "safety": {"require_stop_device": False},
                            # the tablet makes the run live: the simulated arm 50 times faster here
                            "driver": {"name": "simulated", "options": {"speed": 50}}})
    session = build_session(cfg, extra_observers=[JsonlLog(JsonlLogOptions(path=log))])
    session.policy = NudgeFirst()
    tablet = session.responder
    thread = threading.Thread(target=session.run, daemon=True)
    thread.start()
    shown = {}
    try:
        deadline = time.monotonic() + 60
        while thread.is_alive():
            assert time.monotonic() < deadline, "the run did not finish"
            question = tablet.current
            if question is not None and not question.outcome:
                shown = tablet.view()["question"]
                assert tablet.submit(1, question.number, choice) == "accepted"
            time.sleep(0.01)
    finally:
        tablet.close()
        for obs in session.observers:
            obs.close()
    return [e for s in read_sessions(log, warn=lambda text: None) for e in s], shown


def test_the_plugin_registers_through_its_entry_point(registry):
    assert registry.get("domain", "feeding_shared").plugin == "shared_control"
    assert not registry.failures


@pytest.mark.realtime
def test_a_plugins_own_interaction_shows_its_own_content_and_moves_the_fork(registry, tmp_path):
    from empc_shared_control import NUDGES  # (importable once the plugin is on the path)

    events, shown = _run(tmp_path, "A bit to the left")
    # the tablet shows the plugin's question, not another of the same form (the shapes)
    assert shown["form"] == "choice" and shown["options"] == list(NUDGES)
    assert shown["prompt"].startswith("Where should the fork go into the ") and shown["image"]
    query = next(e for e in events if e["event"] == "query")
    assert (query["query"], query["form"], query["effect"]) == ("nudge", "choice", "parameter")
    start = next(e for e in events if e["event"] == "session_start")
    assert start["interactions"]["nudge"] == {"form": "choice", "effect": "parameter"}
    assert "nudge" not in start["engagement_only"]  # its answer changes what the robot does
    revision = next(e for e in events if e["event"] == "plan_revision")
    assert revision["t"] == 1 and revision["steps"][0]["info"]["nudge_m"] == [0.0, 0.004]
    assert revision["reason"] == "the person nudged the fork: a bit to the left"
    # the same run answered "Right there": the contact point of step 1 is 4 mm apart, step 2 the same
    still, _ = _run(tmp_path, "Right there")
    moved = {e["t"]: np.array(e["info"]["points_m"]) for e in events if e["event"] == "attempt"}
    kept = {e["t"]: np.array(e["info"]["points_m"]) for e in still if e["event"] == "attempt"}
    assert np.linalg.norm(moved[1] - kept[1], axis=1) == pytest.approx([0.004], abs=1e-9)
    assert np.allclose(moved[2], kept[2])
