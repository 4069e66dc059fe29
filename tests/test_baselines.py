"""The paper's baselines (section VII, paper-notes §6), each a rule on the decision state."""

import math

import numpy as np
import pytest

from empc_core.control.policy import DecisionState
from empc_core.domain import InteractionType, QuerySet
from empc_core.models import WorkloadModel
from empc_core.plugins import get_registry
from empc_core.testing import decision_state

A = math.exp(-0.5)
SKILLS = ("skewer", "scoop", "twirl")
QUERIES = QuerySet(
    [
        InteractionType("shape_mcq", 1.0, 1.0, 0.5),
        InteractionType("draw_points", 2.0, 2.0, 1.0, frozenset(SKILLS), "points"),
    ]
)


def policy(name: str, options=None):
    return get_registry().create("policy", name, options)


def state(**kw) -> DecisionState:
    """Step 1 of 10 ``skewer`` steps, g_{t_k} = 0.1, no load yet, g_des = τ_w = τ_c = 0.5, τ_r = 2."""
    return decision_state(**({"queries": QUERIES, "skills": ["skewer"] * 10, "T": 10,
                              "predicted_confidence": [None] * 9, "rng": np.random.default_rng(0)} | kw))


def name_of(decision):
    return None if decision.query is None else decision.query.name


ALL_CASES = [
    dict(confidence=c, attempt=r, t=t)
    for c in (0.0, 0.3, 0.5, 0.7, 1.0)
    for r in (0, 1, 2)
    for t in (1, 2, 5)
]


def test_always_query_asks_the_assistive_query_at_every_attempt():
    p = policy("always_query")
    for case in ALL_CASES:
        s = state(**case)
        d = p.decide(s)
        assert name_of(d) == "draw_points"
        assert d.forced == s.forced


def test_always_query_picks_the_cheapest_assistive_query():
    queries = QuerySet(
        [
            InteractionType("draw_points", 2.0, 2.0, 1.0, frozenset(SKILLS), "points"),
            InteractionType("yes_no_check", 0.5, 0.5, 0.2, frozenset({"skewer"}), "yes_no"),
        ]
    )
    p = policy("always_query")
    assert name_of(p.decide(state(queries=queries))) == "yes_no_check"  # adds 0.025 < 0.10
    assert name_of(p.decide(state(queries=queries, skills=["scoop"] * 10))) == "draw_points"


def test_never_query_never_asks_even_when_forced():
    p = policy("never_query")
    for case in ALL_CASES:
        d = p.decide(state(**case))
        assert d.query is None
    assert state(confidence=0.0, attempt=2).forced
    assert p.decide(state(confidence=0.0, attempt=2)).query is None


def test_task_confidence_aware_asks_iff_confidence_at_most_tau_c():
    p = policy("task_confidence_aware")
    for case in ALL_CASES:
        d = p.decide(state(**case))
        assert (name_of(d) == "draw_points") == (case["confidence"] <= 0.5)
        assert name_of(d) in (None, "draw_points")


def workload_state(confidence: float) -> DecisionState:
    history = np.zeros((10, 2))
    history[0] = [1.0, 1.0]  # asked already in this step: 0.025·2 = 0.05
    history[1] = [2.0, 2.0]  # 0.10
    history[6] = [2.0, 2.0]  # 0.10
    return state(confidence=confidence, history=history)


def test_workload_aware_boundary():
    # w_t = 0.05 + 0.10 + 0.10 = 0.25; with γ = 2: ask iff 1 − c > 0.5, i.e. c < 0.5
    assert workload_state(0.5).workload_now == pytest.approx(0.25)
    p = policy("workload_aware", {"gamma_scale": 2.0})
    assert name_of(p.decide(workload_state(0.49))) == "draw_points"  # 0.51 > 0.50
    assert p.decide(workload_state(0.51)).query is None  # 0.49 < 0.50
    # with γ = 1: ask iff 1 − c > 0.25, i.e. c < 0.75
    p = policy("workload_aware", {"gamma_scale": 1.0})
    assert name_of(p.decide(workload_state(0.74))) == "draw_points"
    assert p.decide(workload_state(0.76)).query is None
    # with no workload at all any doubt (c < 1) asks, full confidence does not
    assert name_of(p.decide(state(confidence=0.99))) == "draw_points"
    assert p.decide(state(confidence=1.0)).query is None


def test_workload_aware_rejects_negative_gamma():
    with pytest.raises(Exception, match="gamma_scale"):
        policy("workload_aware", {"gamma_scale": -1.0})


@pytest.mark.parametrize("g_des", [0.2, 0.5, 0.8])
def test_random_asks_at_the_first_attempt_with_probability_g_des(g_des):
    p = policy("random")
    s = state(g_des=g_des, rng=np.random.default_rng(1234))
    n = 4000
    names = [name_of(p.decide(s)) for _ in range(n)]
    asked = sum(q is not None for q in names)
    # Hoeffding: P(|p̂ − g_des| ≥ 0.04) ≤ 2·exp(−2·4000·0.04²) ≈ 6e-6
    assert abs(asked / n - g_des) < 0.04
    # the type is uniform over the feasible ones (both here); Hoeffding over the ≈ 4000·g_des
    # asked: 2·exp(−2·4000·g_des·(0.04/√g_des)²) = 2·exp(−12.8) again
    easy = sum(q == "shape_mcq" for q in names)
    assert abs(easy / asked - 0.5) < 0.04 / math.sqrt(g_des)


def test_random_later_attempts_ask_only_when_forced():
    p = policy("random")
    rng = np.random.default_rng(5)
    for _ in range(200):
        assert p.decide(state(g_des=1.0, attempt=1, confidence=0.0, rng=rng)).query is None
        assert p.decide(state(g_des=1.0, attempt=2, confidence=0.9, rng=rng)).query is None
        d = p.decide(state(g_des=0.0, attempt=2, confidence=0.0, rng=rng))
        assert name_of(d) == "draw_points" and d.forced


def test_random_obeys_the_constraint_at_the_first_attempt():
    # τ_r = 0: the first attempt is the last, so a low confidence forces assistance
    p = policy("random")
    rng = np.random.default_rng(6)
    for g_des in (0.0, 0.5, 1.0):
        for _ in range(100):
            d = p.decide(state(g_des=g_des, tau_r=0, confidence=0.0, rng=rng))
            assert name_of(d) == "draw_points" and d.forced


@pytest.mark.parametrize(
    "g_des, steps",
    [
        (0.5, [2, 4, 6, 8, 10]),  # round(1/0.5) = 2
        (0.2, [5, 10]),  # round(1/0.2) = 5
        (0.8, list(range(1, 11))),  # round(1.25) = 1
        (1.0, list(range(1, 11))),
        (0.3, [3, 6, 9]),  # round(3.33) = 3
        (0.0, []),
        # halves round up (1/0.4 = 2.5 and 1/(2/9) = 4.5 exactly in binary floating point):
        # Python's round() would give 2 and 4 (half to even), floor() 2 and 4
        (0.4, [3, 6, 9]),
        (2 / 9, [5, 10]),
        (2 / 3, [2, 4, 6, 8, 10]),  # 1.5 → 2 either way
    ],
)
def test_periodic_asks_every_round_one_over_g_des_steps(g_des, steps):
    p = policy("periodic")
    rng = np.random.default_rng(7)
    asked = [t for t in range(1, 11) if p.decide(state(t=t, g_des=g_des, rng=rng)).query is not None]
    assert asked == steps


def test_periodic_later_attempts_ask_only_when_forced():
    p = policy("periodic")
    rng = np.random.default_rng(8)
    for t in range(1, 11):
        assert p.decide(state(t=t, g_des=1.0, attempt=1, confidence=0.0, rng=rng)).query is None
        d = p.decide(state(t=t, g_des=0.2, attempt=2, confidence=0.0, rng=rng))
        assert name_of(d) == "draw_points" and d.forced


def test_periodic_query_type_is_drawn_from_the_feasible_ones():
    p = policy("periodic")
    rng = np.random.default_rng(9)
    names = {name_of(p.decide(state(t=2, g_des=0.5, rng=rng))) for _ in range(100)}
    assert names == {"shape_mcq", "draw_points"}
    # forced at a periodic step: only the assistive one
    names = {name_of(p.decide(state(t=2, g_des=0.5, tau_r=0, confidence=0.0, rng=rng))) for _ in range(100)}
    assert names == {"draw_points"}


def test_baseline_names():
    expected = {
        "always_query": "AlwaysQuery",
        "never_query": "NeverQuery",
        "task_confidence_aware": "TaskConfidenceAware",
        "random": "Random",
        "periodic": "Periodic",
    }
    for key, name in expected.items():
        assert policy(key).name == name
    assert policy("workload_aware", {"gamma_scale": 1.0}).name == "WorkloadAware"


def test_the_cheapest_assistive_query_is_cheapest_at_lag_zero():
    # lag 0 weighs q_d only, lag 1 q_rd only: "push" [2, 0] adds 0.2 now, "nod" [0, 1] nothing
    queries = QuerySet([InteractionType("push", 2.0, 0.0, 1.0, frozenset(SKILLS), "points"),
                        InteractionType("nod", 0.0, 1.0, 0.5, frozenset(SKILLS), "yes_no")])
    model = WorkloadModel(np.array([[0.1, 0.0], [0.0, 0.1]] + [[0.0, 0.0]] * 8))
    s = state(queries=queries, workload=model)
    assert s.cheapest_assistive().name == "nod"
    assert name_of(policy("always_query").decide(s)) == "nod"


def test_never_query_reports_whether_the_decision_was_forced():
    p = policy("never_query")
    for case in ALL_CASES:
        s = state(**case)
        assert p.decide(s).forced == s.forced
    assert p.decide(state(confidence=0.0, attempt=2)).forced is True
