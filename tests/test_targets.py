"""``Policy.targets_read``: which of the user's targets a policy reads, the promise checked on
every run (``UnreadTarget``), and the built-in policies deciding the same whatever the value of
a target they leave out."""

from __future__ import annotations

import math

import numpy as np
import pytest

from empc_core.config import parse_run_config
from empc_core.control.policy import Decision, Policy
from empc_core.control.targets import TARGETS, UnreadTarget, targets_read
from empc_core.defaults import deep_merge
from empc_core.errors import PluginContractError
from empc_core.plugins import get_registry
from empc_core.runner import build_session

#: What each built-in policy reads (E-MPC's ablations drop the target of the cost they drop).
READS = {
    "empc": {"g_des", "tau_w"},
    "no_workload_cst": {"g_des"},
    "no_engagement_track": {"tau_w"},
    "no_fake_queries": {"g_des", "tau_w"},
    "transparent_empc": {"g_des", "tau_w"},
    "always_query": set(),
    "never_query": set(),
    "task_confidence_aware": set(),
    "workload_aware": set(),
    "random": {"g_des"},
    "periodic": {"g_des"},
}


def build(policy: str, g_des: float = 0.5, tau_w: float = 0.5, options: dict | None = None, **sections):
    cfg = deep_merge({"domain": {"name": "feeding", "options": {"p_success": 0.7}},
                      "policy": {"name": policy, "options": options or {}},
                      "user": {"g_des": g_des, "tau_w": tau_w}}, sections)
    return build_session(parse_run_config(cfg, "test"))


@pytest.mark.parametrize("name", sorted(READS))
def test_each_built_in_policy_declares_what_it_reads(name):
    options = {"gamma_scale": 1.0} if name == "workload_aware" else {}
    policy = get_registry().create("policy", name, options) if name == "workload_aware" else build(name).policy
    assert targets_read(policy) == READS[name]


def steps_without_targets(session, seed):
    return [(s.t, s.skill, s.attempts, s.success, s.queries, s.engagement, s.workload)
            for s in session.run(seed).steps]


@pytest.mark.parametrize("name", sorted(n for n, r in READS.items() if r != {"g_des", "tau_w"}))
def test_a_policy_that_leaves_a_target_out_runs_the_same_for_every_value_of_it(name):
    """The promise itself, on real runs: only the targets it reads change what it does."""
    options = {"gamma_scale": 1.5} if name == "workload_aware" else {}
    values = {"g_des": (0.2, 0.5, 0.8), "tau_w": (0.25, 1.0)}
    for target in TARGETS - READS[name]:
        runs = []
        for value in values[target]:
            session = build(name, options=options, **{target: value})
            runs.append([steps_without_targets(session, seed) for seed in range(6)])
        assert all(r == runs[0] for r in runs[1:]), f"{name} changed with {target}"


def test_a_policy_that_reads_a_target_runs_differently_for_another_value():
    """(The check above can fail: E-MPC, which reads both, does change with each.)"""
    for target, (lo, hi) in {"g_des": (0.2, 0.8), "tau_w": (0.25, 1.0)}.items():
        a = [steps_without_targets(build("empc", **{target: lo}), s) for s in range(6)]
        b = [steps_without_targets(build("empc", **{target: hi}), s) for s in range(6)]
        assert a != b, target


class ReadsGDesSecretly(Policy):
    name = "ReadsGDesSecretly"
    targets_read = frozenset({"tau_w"})

    def decide(self, state):
        return Decision(state.cheapest_assistive() if state.confidence < state.g_des else None)


def test_a_policy_that_breaks_its_promise_fails_the_run_naming_itself_and_the_target():
    session = build("never_query")
    session.policy = ReadsGDesSecretly()
    with pytest.raises(PluginContractError, match=(
            r"policy 'ReadsGDesSecretly' used DecisionState.g_des, but its targets_read \(\['tau_w'\]\) leaves "
            r"'g_des' out: add 'g_des' to the policy's targets_read \(docs/plugin-api.md\)")):
        session.run(0)


class ReadsBoth(Policy):
    name = "ReadsBoth"

    def decide(self, state):
        ok = state.g_des > 0.1 and state.tau_w < 2
        return Decision(None if ok else state.cheapest_assistive())


def test_a_policy_that_does_not_say_reads_both_targets_as_plain_numbers():
    session = build("never_query")
    session.policy = ReadsBoth()
    assert len(session.run(0).steps) == 10


class Duck:
    """A policy not derived from Policy, without the attribute."""

    name = "Duck"

    def reset(self, seed=None):
        pass

    def decide(self, state):
        assert isinstance(state.g_des, float) and isinstance(state.tau_w, float)
        return Decision(None)


def test_a_policy_without_the_attribute_reads_both():
    session = build("never_query")
    session.policy = Duck()
    assert targets_read(Duck()) == TARGETS
    session.run(0)


@pytest.mark.parametrize("bad, message", [
    (frozenset({"g_des", "engagement"}), r"targets_read names \['engagement'\], which are not targets of the "
                                         r"decision state; allowed: \['g_des', 'tau_w'\]"),
    ("g_des", r"targets_read must be a set of target names from \['g_des', 'tau_w'\], got 'g_des'"),
    (0.5, r"targets_read must be a set of target names"),
])
def test_an_unknown_or_malformed_declaration_is_refused(bad, message):
    class Odd(Policy):
        name = "Odd"
        targets_read = bad

        def decide(self, state):
            return Decision(None)

    session = build("never_query")
    session.policy = Odd()
    with pytest.raises(PluginContractError, match=r"policy 'Odd': " + message):
        session.run(0)


USES = {
    "comparison": lambda u: 0.3 < u,
    "reflected comparison": lambda u: u >= 0.3,
    "equality": lambda u: u == 0.5,
    "subtraction": lambda u: 1.0 - u,
    "division": lambda u: 1.0 / u,
    "power": lambda u: u ** 2,
    "float()": float,
    "bool()": bool,
    "math.floor": math.floor,
    "round": round,
    "hash": hash,
    "a dict key": lambda u: {(u, 1): 0},
    "format": lambda u: f"{u:.2f}",
    "str": str,
    "numpy array minus": lambda u: np.array([0.1, 0.2]) - u,
    "numpy scalar minus": lambda u: np.float64(0.5) - u,
    "np.maximum": lambda u: np.maximum(0.0, u),
    "np.asarray": lambda u: np.asarray(u, dtype=float),
    "max()": lambda u: max(0.2, u),
    "divmod": lambda u: divmod(u, 1),
    "bitwise or": lambda u: u | 1,
    "iteration": list,
    "an attribute": lambda u: u.real,
}


@pytest.mark.parametrize("use", sorted(USES))
def test_every_use_of_an_unread_target_is_refused(use):
    u = UnreadTarget("tau_w", "P", frozenset({"g_des"}))
    with pytest.raises(PluginContractError, match=r"policy 'P' used DecisionState.tau_w"):
        USES[use](u)


def test_an_unread_target_still_shows_in_a_traceback():
    assert repr(UnreadTarget("g_des", "P", frozenset())) == "<g_des: not read by policy 'P'>"


def test_empc_ablations_give_the_same_problem_cost_whatever_the_dropped_target():
    """E-MPC without a cost term enters its target as 0.0 (weight 0 · anything finite = 0)."""
    from empc_core.control.problem import evaluate

    a = build("no_engagement_track", g_des=0.2)
    b = build("no_engagement_track", g_des=0.8)
    states = []

    class Keep:
        def __init__(self, inner):
            self.inner, self.name, self.targets_read = inner, inner.name, inner.targets_read

        def reset(self, seed=None):
            self.inner.reset(seed)

        def decide(self, state):
            states.append((self.inner, state))
            return self.inner.decide(state)

    for s in (a, b):
        s.policy = Keep(s.policy)
        s.run(3)
    half = len(states) // 2
    assert half and len(states) == 2 * half
    for (pa, sa), (pb, sb) in zip(states[:half], states[half:]):
        problem_a, _ = pa.problem(sa)
        problem_b, _ = pb.problem(sb)
        assert problem_a.g_des == problem_b.g_des == 0.0
        seqs = np.zeros((1, problem_a.horizon), dtype=int)
        assert evaluate(problem_a, seqs).cost.tolist() == evaluate(problem_b, seqs).cost.tolist()
