"""E-MPC remembers solutions per process, keyed by everything the problem is built from
(docs/model.md): a repeated state is not solved twice, two states that differ in anything the
problem reads are never confused, and the cache keeps its most recently used entries."""

from __future__ import annotations

from collections import OrderedDict

import pytest

from empc_core.control import empc as empc_module
from empc_core.control.policy import DecisionState
from empc_core.domain import InteractionType, QuerySet
from empc_core.models import EngagementState
from empc_core.plugins import get_registry
from empc_core.testing import decision_state

QUERIES = QuerySet([InteractionType("chat", 1.0, 1.0, 0.5),
                    InteractionType("show", 2.0, 2.0, 1.0, frozenset({"a"}), "points"),
                    InteractionType("tell", 2.0, 2.0, 1.0, frozenset({"b"}), "points")])


def state(**kw) -> DecisionState:
    return decision_state(**({"queries": QUERIES, "skills": ["a"] * 6, "T": 6, "predicted_confidence": [None] * 5,
                              "g_des": 0.0, "tau_r": 0, "explain": False} | kw))


@pytest.fixture
def solves(monkeypatch):
    """A fresh cache, and a count of the problems actually solved."""
    monkeypatch.setattr(empc_module, "_SOLUTIONS", OrderedDict())
    calls = []
    real = empc_module.solve

    def counting(problem):
        calls.append(problem)
        return real(problem)

    monkeypatch.setattr(empc_module, "solve", counting)
    return calls


def policy(**options):
    return get_registry().create("policy", "empc", {"horizon": 5, "lambda_w": 100.0, **options})


def names(decisions):
    return [None if d.query is None else d.query.name for d in decisions]


def test_a_repeated_state_is_solved_once(solves):
    p = policy()
    first, again = p.decide(state()), p.decide(state())
    assert len(solves) == 1 and names([first]) == names([again])
    other = policy()  # the cache is the process's, not the instance's
    other.decide(state())
    assert len(solves) == 1


def test_without_a_cache_every_decision_is_solved(solves):
    p = policy(cache_size=0)
    p.decide(state())
    p.decide(state())
    assert len(solves) == 2 and len(empc_module._SOLUTIONS) == 0
    # nor does it read what a caching instance remembered
    policy().decide(state())
    assert len(solves) == 3 and len(empc_module._SOLUTIONS) == 1
    p.decide(state())
    assert len(solves) == 4 and len(empc_module._SOLUTIONS) == 1


def test_the_cache_keeps_the_most_recently_used(solves):
    p = policy(cache_size=2)
    a, b, c = state(g_des=0.1), state(g_des=0.2), state(g_des=0.3)
    for s in (a, b, a, c):  # a is used again before c arrives: b is the one dropped
        p.decide(s)
    assert len(solves) == 3
    p.decide(a)
    assert len(solves) == 3
    p.decide(b)
    assert len(solves) == 4
    assert len(empc_module._SOLUTIONS) == 2


# Pairs of states that differ only in what the key must see; each forced step asks the query
# that assists its skill, so confusing the two states would ask the wrong one.
PAIRS = {
    "the current skill": (dict(skills=["a"] * 6, confidence=0.0), dict(skills=["b"] + ["a"] * 5, confidence=0.0)),
    "the skill at the horizon's last step": (
        dict(skills=["a"] * 6, predicted_confidence=[None, None, None, 0.0, None]),
        dict(skills=["a"] * 4 + ["b", "a"], predicted_confidence=[None, None, None, 0.0, None])),
    "the prediction for the horizon's last step": (
        dict(predicted_confidence=[None] * 5), dict(predicted_confidence=[None, None, None, 0.0, None])),
    "the age of the last query": (
        dict(t=3, skills=["a"] * 8, T=8, engagement=EngagementState(0.9, 1), g_des=0.9),
        dict(t=2, skills=["a"] * 8, T=8, engagement=EngagementState(0.9, 2), g_des=0.9)),
}


@pytest.mark.parametrize("what", PAIRS)
def test_states_that_differ_in_what_the_problem_reads_are_not_confused(solves, what):
    one, two = (state(**kw, explain=True) for kw in PAIRS[what])
    if what == "the age of the last query":
        one.predicted_confidence = two.predicted_confidence = [None] * 7
    fresh = [policy(cache_size=0).decide(s).explanation["planned"] for s in (one, two)]
    assert fresh[0] != fresh[1]  # the two states call for different plans
    cached = policy()
    # the explanation replays the remembered sequence: a confused key would show here
    assert [cached.decide(s).explanation["planned"] for s in (one, two)] == fresh
    assert len(solves) == 4


def test_steps_of_different_skills_that_allow_the_same_queries_share_a_solution(solves):
    """The skills enter the problem only through each step's feasible actions (docs/model.md):
    when the same query assists both skills, "a" and "b" allow the same actions and the two
    states make one problem (as in the paper's study, where the drawing assists every skill)."""
    both = QuerySet([InteractionType("chat", 1.0, 1.0, 0.5), InteractionType("show", 2.0, 2.0, 1.0, frozenset({"a", "b"}), "points")])
    p = policy()
    one = state(tau_r=2, skills=["a"] * 6, queries=both)
    two = state(tau_r=2, skills=["a", "b", "a", "b", "b", "a"], queries=both)
    assert p.problem(one)[0].allowed.tolist() == p.problem(two)[0].allowed.tolist()
    assert names([p.decide(one), p.decide(two)]) == names([policy(cache_size=0).decide(s) for s in (one, two)])
    assert len(solves) == 3  # the two uncached decisions, and one solve for both cached ones


@pytest.mark.parametrize("retries", [0, 2])
def test_a_forced_first_step_of_another_skill_is_another_problem(solves, retries):
    """At the first step the skill matters when the step is forced (only its assistive query is
    allowed), with or without retries left at the later steps."""
    one = state(tau_r=retries, attempt=retries, confidence=0.0, skills=["a"] * 6, explain=True)
    two = state(tau_r=retries, attempt=retries, confidence=0.0, skills=["b"] + ["a"] * 5, explain=True)
    cached = policy()
    planned = [cached.decide(s).explanation["planned"] for s in (one, two)]
    assert planned[0][0] == "show" and planned[1][0] == "tell"
    assert len(solves) == 2
    # and the later steps' rows remembered for one window of skills are not those of another
    three = state(tau_r=retries, skills=["a", "b", "b", "b", "b", "b"], explain=True)
    assert cached.decide(three).explanation["planned"] == policy(cache_size=0).decide(three).explanation["planned"]


def test_the_remembered_rows_are_the_rows_of_the_window_of_skills():
    p = policy()
    for skills in (["a"] * 6, ["a", "b", "b", "a", "b", "a"], ["b", "a", "b", "a", "a", "b"], ["a"] * 6):
        for t in (1, 2):
            s = state(tau_r=2, skills=skills, t=t)
            p._of_queries(s)
            length = min(5, 6 - t + 1)
            assert list(p._allowed_rows(s, length)) == p._rows_by_step(s, length), (skills, t)


def test_forget_empties_every_memory_and_the_next_decision_is_the_same(solves):
    from empc_core.control import enumeration, forget, problem

    p = policy()
    first = p.decide(state(explain=True))
    assert len(empc_module._SOLUTIONS) == 1 and empc_module._HISTORY_BYTES and enumeration._SCREENS.items
    assert enumeration._SCREEN_WORKLOADS.items
    forget()
    for table in ("_SOLUTIONS", "_HISTORY_BYTES", "_ROWS", "_SEQUENCES", "_PREFIXES", "_ROW_TABLES"):
        assert not getattr(empc_module, table), table
    for memo in ("_SCREENS", "_SCREEN_WORKLOADS", "_STRUCTURES", "_COEFFICIENTS", "_COEFFICIENT_STEPS"):
        assert not getattr(enumeration, memo).items and getattr(enumeration, memo).size == 0, memo
    assert not enumeration._IMPACT_PRODUCTS and not enumeration._LAG_PRODUCTS
    assert not problem._LAG_CONTRIBUTIONS and not problem._HISTORY_WORKLOADS and not problem._CHECKED_ARRAYS
    again = p.decide(state(explain=True))  # solved anew (the instance's own tables stay valid)
    assert len(solves) == 2 and again.explanation == first.explanation
