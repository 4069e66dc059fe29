"""Runs that differ only in a target their policy does not read are simulated once: the rows a
shard gives are those of each condition's own session, whatever the process simulated before,
and the simulations are counted."""

from __future__ import annotations

import pytest

from empc_core.config import parse_run_config
from empc_core.defaults import deep_merge
from empc_core.metrics import METRIC_NAMES
from empc_core.runner import build_session
from empc_core.session import Session
from empc_core.shards import trajectories
from empc_core.shards.rollouts import run_shard
from empc_core.shards.units import Condition, cut_shards


def resolved(policy: str, g_des: float, tau_w: float, options: dict | None = None, **sections) -> dict:
    cfg = deep_merge({"domain": {"name": "feeding", "options": {"p_success": 0.7}},
                      "policy": {"name": policy, "options": options or {}},
                      "user": {"g_des": g_des, "tau_w": tau_w}}, sections)
    return parse_run_config(cfg, "test").model_dump(mode="json")


def direct_rows(run: dict, seeds) -> list[tuple]:
    """What the condition's own session gives, rollout by rollout (the rows before sharing)."""
    session = build_session(parse_run_config(run, "test"))
    rows = []
    for seed in seeds:
        result = session.run(seed)
        m, steps = result.metrics, result.steps
        rows.append((*(getattr(m, n) for n in METRIC_NAMES), len(steps), sum(s.attempts for s in steps),
                     sum(len(s.queries) for s in steps), sum(s.success for s in steps)))
    return rows


@pytest.fixture(autouse=True)
def fresh_memory():
    trajectories.forget()
    yield
    trajectories.forget()


def test_what_is_left_out_of_the_key():
    assert trajectories.shared_key(resolved("empc", 0.5, 0.5)) is None
    key, unread = trajectories.shared_key(resolved("always_query", 0.5, 0.5))
    assert unread == {"g_des", "tau_w"}
    assert key == trajectories.shared_key(resolved("always_query", 0.8, 0.25))[0]
    assert key != trajectories.shared_key(resolved("never_query", 0.5, 0.5))[0]
    assert trajectories.shared_key(resolved("random", 0.5, 0.5))[1] == {"tau_w"}
    assert trajectories.shared_key(resolved("no_workload_cst", 0.5, 0.5))[1] == {"tau_w"}
    assert trajectories.shared_key(resolved("no_engagement_track", 0.5, 0.5))[1] == {"g_des"}
    k1 = trajectories.shared_key(resolved("workload_aware", 0.5, 0.5, {"gamma_scale": 1.0}))[0]
    k2 = trajectories.shared_key(resolved("workload_aware", 0.5, 0.5, {"gamma_scale": 2.0}))[0]
    assert k1 != k2  # options are part of what a run is


def test_runs_that_cannot_be_shared():
    # observers see every event, targets included
    assert trajectories.shared_key(resolved("always_query", 0.5, 0.5, observers=[{"name": "table"}])) is None
    # a scripted g_des change: the recorded g_des varies by step, so g_des stays in the key
    scheduled = resolved("always_query", 0.5, 0.5, user={"g_des_schedule": [{"step": 3, "g_des": 0.8}]})
    assert trajectories.shared_key(scheduled)[1] == {"tau_w"}
    assert trajectories.shared_key(resolved("random", 0.5, 0.5, user={"g_des_schedule": [{"step": 3, "g_des": 0.8}]})) \
        == trajectories.shared_key(resolved("random", 0.5, 0.5, user={"g_des_schedule": [{"step": 3, "g_des": 0.8}]}))
    # a responder that binds to its session (the tablet) could read the targets there
    tablet = resolved("always_query", 0.5, 0.5, responder={"name": "tablet"})
    assert trajectories.shared_key(tablet) is None


CONDITIONS = [
    ("always_query", 0.2, 0.5, None), ("always_query", 0.8, 0.25, None), ("always_query", 0.5, 1.0, None),
    ("workload_aware", 0.2, 0.5, {"gamma_scale": 1.5}), ("workload_aware", 0.8, 0.75, {"gamma_scale": 1.5}),
    ("random", 0.8, 0.25, None), ("random", 0.8, 1.0, None), ("random", 0.2, 1.0, None),
    ("no_workload_cst", 0.8, 0.25, None), ("no_workload_cst", 0.8, 1.0, None),
    ("no_engagement_track", 0.2, 0.5, None), ("no_engagement_track", 0.8, 0.5, None),
    ("empc", 0.8, 0.5, None),
]


@pytest.mark.parametrize("order", ["as listed", "reversed"])
def test_shard_rows_are_each_conditions_own_rows_whatever_ran_before(order):
    runs = [resolved(p, g, w, o) for p, g, w, o in CONDITIONS]
    expected = [direct_rows(run, range(2, 7)) for run in runs]
    picked = list(range(len(runs)))[:: 1 if order == "as listed" else -1]
    conditions = [Condition(runs[i], 7, f"c{i}") for i in picked]
    shards = cut_shards(conditions, 12, {"empc": "test"})  # units start at seeds 0, 5, ...
    got: dict[int, list] = {}
    for shard in shards:
        for unit, rows in zip(shard.units, run_shard(shard)):
            for k, row in enumerate(rows):
                got.setdefault(picked[unit.condition], {})[unit.start + k] = tuple(row)
    for i, rows in enumerate(expected):
        assert [got[i][seed] for seed in range(2, 7)] == [pytest.approx(r, abs=0) for r in rows], CONDITIONS[i]
        assert [got[i][seed] == r for seed, r in zip(range(2, 7), rows)] == [True] * 5


def test_a_shared_run_is_simulated_once_per_seed(monkeypatch):
    calls = []
    real = Session.run

    def counting(self, seed=None, resume=None):
        calls.append((self.policy.name, seed))
        return real(self, seed, resume)

    monkeypatch.setattr(Session, "run", counting)
    conditions = [Condition(resolved("always_query", g, w), 4, "") for g in (0.2, 0.5, 0.8) for w in (0.25, 1.0)]
    conditions.append(Condition(resolved("empc", 0.5, 0.5), 4, ""))
    conditions.append(Condition(resolved("empc", 0.8, 0.5), 4, ""))
    for shard in cut_shards(conditions, 8, {"empc": "test"}):
        run_shard(shard)
    assert sorted(calls) == sorted([("AlwaysQuery", s) for s in range(4)] + [("EMPC", s) for s in range(4)] * 2)
