import json
from pathlib import Path

from empc_core.config import load_run_config
from empc_core.runner import build_session

CONFIG = Path(__file__).resolve().parents[3] / "configs" / "hair_grooming.yaml"


class _Collect:
    def __init__(self):
        self.events = []

    def on_event(self, event):
        self.events.append(event)


def test_end_to_end_run():
    cfg = load_run_config(CONFIG)
    sink = _Collect()
    session = build_session(cfg, str(CONFIG), extra_observers=[sink])
    result = session.run(3)
    assert len(result.steps) == cfg.task.steps
    for event in sink.events:
        json.dumps(event)
    kinds = {e["event"] for e in sink.events}
    assert {"session_start", "decision", "attempt", "step_end", "session_end"} <= kinds
    attempts = [e for e in sink.events if e["event"] == "attempt"]
    assert all("trajectory" in e["info"] for e in attempts)
    # the plan: spray only first on a section, then comb, then smooth
    skills = [s.skill for s in result.steps]
    assert set(skills) <= {"detangle_spray", "comb", "smooth"} and "comb" in skills
