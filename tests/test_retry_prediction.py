"""E-MPC's retry-aware prediction: the expected forced queries of retries, by hand."""

from __future__ import annotations

import numpy as np
import pytest

from empc_core.control import MPCProblem, branch_and_bound, enumerate_solve, evaluate
from empc_core.control.empc import EMPC, EMPCOptions
from empc_core.control.policy import DecisionState
from empc_core.domain import InteractionType, QuerySet
from empc_core.models import EngagementState, WorkloadModel
from empc_core.testing import decision_state

HARD = InteractionType("draw", 2, 2, 1.0, frozenset({"skewer"}), "points")
EASY = InteractionType("mcq", 1, 1, 0.5, frozenset(), "choice")
KERNEL = np.full((10, 2), 0.025)


def _state(**over) -> DecisionState:
    return decision_state(**({"queries": QuerySet([HARD, EASY]), "skills": ["skewer", "skewer", "skewer"], "T": 3,
                              "predicted_confidence": [None, None], "confidence": 0.3,
                              "workload": WorkloadModel(KERNEL), "retry_counts": {"skewer": (3, 1, 1, 1)}} | over))


def _empc(retries: bool = True) -> EMPC:
    return EMPC(EMPCOptions(horizon=5, lambda_w=100.0, retries_in_prediction=retries, cache_size=0))


def test_expected_loads_by_hand():
    allowed = np.ones((3, 3), dtype=bool)
    loads = _empc().expected_retry_loads(_state(), allowed)
    # l = 0: a low first attempt with retries left: (k_low + m·0.5)/(n_low + m) = (1 + 1)/(1 + 2)
    # l ≥ 1: (k + m·0.1)/(n + m) = (1 + 0.2)/(3 + 2); times q_draw = [2, 2]
    np.testing.assert_allclose(loads, [[4 / 3, 4 / 3], [0.48, 0.48], [0.48, 0.48]])
    assert _empc(False).expected_retry_loads(_state(), allowed) is None
    # a confident attempt, or no retry left (the constraint is exact there): nothing at l = 0
    assert _empc().expected_retry_loads(_state(confidence=0.9), allowed)[0].tolist() == [0.0, 0.0]
    assert _empc().expected_retry_loads(_state(attempt=2), allowed)[0].tolist() == [0.0, 0.0]
    # a skill no query assists is never forced to ask
    loads = _empc().expected_retry_loads(_state(skills=["skewer", "wipe", "skewer"]), allowed)
    assert loads[1].tolist() == [0.0, 0.0]


def test_expected_loads_add_to_the_workload_like_the_past():
    p = MPCProblem(loads=[[0, 0], [2, 2]], impacts=[0, 1.0], allowed=np.ones((3, 2), bool), g_tk=0.1, age=1,
                   step_decay=0.6, kernel=KERNEL, bias=0.0, history=np.zeros((10, 2)), g_des=0.5, tau_w=0.5,
                   expected_loads=[[0, 0], [0.2, 0.2], [0, 0]])
    # step 1's expected [0.2, 0.2] adds 0.025·0.4 = 0.01 from step 1 on, unless step 1 asks the exempt action 1
    np.testing.assert_allclose(evaluate(p, np.array([[1, 0, 0]])).workload, [[0.1, 0.11, 0.11]])
    np.testing.assert_allclose(evaluate(p, np.array([[0, 0, 0]])).workload, [[0.0, 0.01, 0.01]])
    exempt = MPCProblem(loads=[[0, 0], [2, 2]], impacts=[0, 1.0], allowed=np.ones((3, 2), bool), g_tk=0.1, age=1,
                        step_decay=0.6, kernel=KERNEL, bias=0.0, history=np.zeros((10, 2)), g_des=0.5, tau_w=0.5,
                        expected_loads=[[0, 0], [0.2, 0.2], [0, 0]], retry_exempt=[[0, 1], [0, 1], [0, 1]])
    np.testing.assert_allclose(evaluate(exempt, np.array([[0, 1, 0]])).workload, [[0.0, 0.1, 0.1]])
    np.testing.assert_allclose(evaluate(exempt, np.array([[0, 0, 0]])).workload, [[0.0, 0.01, 0.01]])
    with pytest.raises(Exception, match="expected_loads"):
        MPCProblem(loads=[[0, 0], [2, 2]], impacts=[0, 1.0], allowed=np.ones((3, 2), bool), g_tk=0.1, age=1,
                   step_decay=0.6, kernel=KERNEL, bias=0.0, history=np.zeros((10, 2)), g_des=0.5, tau_w=0.5,
                   expected_loads=[[0, 0]])


def test_the_solver_stays_exact_with_expected_loads():
    rng = np.random.default_rng(0)
    for _ in range(40):
        horizon = int(rng.integers(2, 7))
        p = MPCProblem(loads=[[0, 0], [2, 2], [1, 1]], impacts=[0, 1.0, 0.5], allowed=np.ones((horizon, 3), bool),
                       g_tk=float(rng.random()), age=int(rng.integers(0, 3)), step_decay=0.6, kernel=KERNEL, bias=0.0,
                       history=np.zeros((10, 2)) + rng.random((10, 2)) * 0.5, g_des=float(rng.random()),
                       tau_w=float(rng.random()), expected_loads=rng.random((horizon, 2)),
                       retry_exempt=rng.random((horizon, 3)) < 0.4)
        assert branch_and_bound(p).cost == pytest.approx(enumerate_solve(p, compile_small=False).cost, rel=1e-9)
        assert enumerate_solve(p).cost == pytest.approx(enumerate_solve(p, compile_small=False).cost, rel=1e-9)


def test_a_likely_forced_retry_is_asked_for_now_instead_of_an_engagement_only_query():
    # a low-confidence attempt of a skill whose retries were always forced: the one-attempt plan
    # asks the easy engagement-only query (and the retry will add the drawing); the retry-aware
    # plan asks the drawing now, which makes the retry unneeded
    history = np.zeros((10, 2))
    history[1:3] = [[1.0, 1.0]] * 2
    state = _state(history=history, g_des=0.5, engagement=EngagementState(0.4, 0), T=5, skills=["skewer"] * 5,
                   predicted_confidence=[None] * 4, retry_counts={"skewer": (4, 4, 4, 4)})
    assert _empc(False).decide(state).query.name == "mcq"
    assert _empc(True).decide(state).query.name == "draw"


def test_the_explanation_shows_the_expected_retry_loads():
    state = _state()
    assert "expected_retry_loads" not in _empc(False).decide(state).explanation
    loads = _empc(True).decide(state).explanation["expected_retry_loads"]
    assert loads[0] == pytest.approx([4 / 3, 4 / 3]) and loads[1] == pytest.approx([0.48, 0.48])
