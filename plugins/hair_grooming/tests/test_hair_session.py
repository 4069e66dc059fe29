import json
from pathlib import Path

import pytest

from empc_core.config import load_run_config
from empc_core.runner import build_session
from empc_core.testing import check_records

CONFIG = Path(__file__).resolve().parents[3] / "configs" / "hair_grooming.yaml"


class _Collect:
    def __init__(self):
        self.events = []

    def on_event(self, event):
        self.events.append(event)


@pytest.mark.slow
def test_end_to_end_run():
    cfg = load_run_config(CONFIG)
    sink = _Collect()
    session = build_session(cfg, str(CONFIG), extra_observers=[sink])
    result = session.run(3)
    assert len(result.steps) == cfg.task.steps
    check_records(session, result)
    for event in sink.events:
        json.dumps(event)
    kinds = {e["event"] for e in sink.events}
    assert {"session_start", "decision", "attempt", "step_end", "session_end"} <= kinds
    attempts = [e for e in sink.events if e["event"] == "attempt"]
    assert all("trajectory" in e["info"] for e in attempts)
    # the plan: section by section, spray (only where tangled, and first), then comb, then smooth
    blocks: list[tuple[str, list[str]]] = []
    for step in result.steps:
        section = step.target.rsplit("_", 1)[0]
        if not blocks or blocks[-1][0] != section:
            blocks.append((section, []))
        blocks[-1][1].append(step.skill)
    assert len(blocks) >= 2
    for i, (section, skills) in enumerate(blocks):
        full = ["detangle_spray", "comb", "smooth"] if skills[0] == "detangle_spray" else ["comb", "smooth"]
        # only the last block may be cut short by the end of the task
        assert skills == full if i < len(blocks) - 1 else skills == full[: len(skills)], (section, skills)
