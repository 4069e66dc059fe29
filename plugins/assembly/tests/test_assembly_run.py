import json
from pathlib import Path

import pytest

from empc_core.config import load_run_config
from empc_core.errors import ConfigError
from empc_core.config import parse_run_config
from empc_core.plugins import get_registry
from empc_core.runner import build_session
from empc_core.testing import check_records

CONFIG = Path(__file__).resolve().parents[3] / "configs" / "assembly.yaml"


class _Collect:
    def __init__(self):
        self.events = []

    def on_event(self, event):
        self.events.append(event)


def test_registered():
    # get() raises for an unknown name; check what was registered, by whom, and what it builds
    from empc_core.domain import DomainContext
    from empc_assembly.domain import AssemblyDomain

    entry = get_registry().get("domain", "assembly")
    assert (entry.kind, entry.name, entry.plugin) == ("domain", "assembly", "assembly")
    domain = get_registry().create("domain", "assembly", {}, DomainContext(steps=5))
    assert isinstance(domain, AssemblyDomain) and domain.name == "assembly"


@pytest.mark.slow
def test_end_to_end_run_gives_T_steps_and_serialisable_events():
    cfg = load_run_config(CONFIG)
    sink = _Collect()
    session = build_session(cfg, str(CONFIG), extra_observers=[sink])
    result = session.run(cfg.seed)
    assert len(result.steps) == cfg.task.steps
    kinds = {e["event"] for e in sink.events}
    assert {"session_start", "decision", "attempt", "step_end", "session_end"} <= kinds
    for e in sink.events:
        json.dumps(e)
    attempts = [e for e in sink.events if e["event"] == "attempt"]
    assert all("trajectory" in e["info"] for e in attempts)
    check_records(session, result)


def test_unknown_option_is_refused():
    with pytest.raises(ConfigError):
        build_session(parse_run_config({"domain": {"name": "assembly", "options": {"nope": 1}}}))
