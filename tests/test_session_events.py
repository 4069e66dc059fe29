"""The session's events carry the keys docs/cli.md lists (a log reader relies on them), and the
policy's own random stream follows the run's seed."""


from empc_core.config import parse_run_config
from empc_core.testing import EventRecorder as Keep
from empc_core.runner import build_session

KEYS = {  # docs/cli.md, "Events"
    "session_start": {"seed", "domain", "policy", "T", "g_des", "tau_w", "skills", "queries"},
    "decision": {"t", "attempt", "skill", "confidence", "query", "forced", "g_des", "tau_w", "engagement_before",
                 "workload_before", "explanation"},
    "query": {"t", "attempt", "query", "prompt", "form", "options"},
    "answer": {"t", "attempt", "query", "answered", "source", "value", "response_time_s", "correct"},
    "attempt": {"t", "attempt", "skill", "target", "success", "assisted", "reason"},
    "step_end": {"t", "skill", "target", "attempts", "success", "queries", "engagement", "workload", "g_des", "tau_w"},
    "session_end": {"metrics"},
}


def session(policy="always_query", p_success=0.5, steps=6):
    return build_session(parse_run_config({"domain": {"name": "yaml", "options": {
        "skills": {"a": ""}, "queries": {"help": {"q_d": 2, "q_rd": 2, "impact": 1.0, "assists": ["a"],
                                                   "form": "points"},
                                          "chat": {"q_d": 1, "q_rd": 1, "impact": 0.5, "options": ["x", "y"]}},
        "confidence": {"model": "oracle"}, "p_success": p_success, "p_assisted": 1.0, "plan": ["a"]}},
        "policy": {"name": policy}, "task": {"steps": steps}}), extra_observers=[Keep()])


def test_every_event_carries_the_documented_keys():
    s = session("empc")
    s.run(0)
    events = s.observers[-1].events
    seen = set()
    for e in events:
        if e["event"] in KEYS:
            seen.add(e["event"])
            assert KEYS[e["event"]] <= set(e), (e["event"], KEYS[e["event"]] - set(e))
    assert seen == set(KEYS)
    start = events[0]
    assert start["queries"] == ["help", "chat"] and start["T"] == 6 and start["skills"] == ["a"] * 6
    for e in events:
        if e["event"] in ("query", "answer"):
            assert isinstance(e["t"], int) and isinstance(e["attempt"], int)


def test_the_policy_stream_follows_the_seed():
    # every attempt succeeds, so only the Random policy's own draws differ between seeds
    s = session("random", p_success=1.0, steps=30)
    runs = [tuple(r.queries for r in s.run(seed).steps) for seed in (0, 1, 0)]
    assert runs[0] == runs[2] and runs[0] != runs[1]
