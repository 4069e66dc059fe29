"""The task-success constraint (paper eq. 6) and the E-MPC policy with its ablations."""

import math

import numpy as np
import pytest

from empc_core.control.empc import EMPC
from empc_core.control.policy import DecisionState
from empc_core.domain import InteractionType, QuerySet
from empc_core.models import EngagementState
from empc_core.plugins import get_registry
from empc_core.testing import decision_state

A = math.exp(-0.5)
SKILLS = ("skewer", "scoop", "twirl")
QUERIES = QuerySet(
    [
        InteractionType("shape_mcq", 1.0, 1.0, 0.5),  # easy, engagement-only
        InteractionType("draw_points", 2.0, 2.0, 1.0, frozenset(SKILLS), "points"),  # hard, assistive
    ]
)
OPTIONS = {"horizon": 5, "lambda_w": 100.0}


def policy(name: str = "empc") -> EMPC:
    return get_registry().create("policy", name, dict(OPTIONS))


def state(**kw) -> DecisionState:
    """Step 1 of 10 (the three skills in turn), g_{t_k} = 0.1, no load yet, g_des = τ_w = τ_c = 0.5, τ_r = 2."""
    return decision_state(**({"queries": QUERIES, "skills": ["skewer", "scoop", "twirl", "skewer", "scoop"] * 2,
                              "T": 10, "predicted_confidence": [None] * 9} | kw))


def name_of(decision) -> str | None:
    return None if decision.query is None else decision.query.name


def random_states(seed: int, n: int):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        T = int(rng.integers(1, 12))
        t = int(rng.integers(1, T + 1))
        t_k = int(rng.integers(0, t + 1))
        history = rng.choice([0.0, 1.0, 2.0, 3.0], size=(10, 2)) * (rng.random((10, 1)) < 0.3)
        yield state(
            t=t,
            T=T,
            attempt=int(rng.integers(0, 3)),
            skills=[str(s) for s in rng.choice(SKILLS, size=T)],
            confidence=float(rng.choice([0.0, 0.5, 1.0, rng.uniform()])),
            predicted_confidence=[None if rng.random() < 0.5 else float(rng.uniform()) for _ in range(T - t)],
            engagement=EngagementState(float(rng.uniform()), t_k),
            history=history,
            g_des=float(rng.uniform()),
            tau_w=float(rng.choice([0.25, 0.5, 0.75, 1.0])),
            tau_r=int(rng.integers(0, 3)),
        )


# ---------------------------------------------------------------- the constraint at the current step


def test_forced_state_property():
    assert state(confidence=0.5, attempt=2).forced  # c ≤ τ_c (boundary) and r = τ_r
    assert state(confidence=0.0, attempt=2).forced
    assert not state(confidence=0.0, attempt=1).forced
    assert not state(confidence=0.51, attempt=2).forced


@pytest.mark.parametrize("confidence", [0.0, 0.5])
def test_low_confidence_and_no_retries_left_forces_assistance_even_at_g_des_zero(confidence):
    # with g_des = 0 the engagement cost alone says "never ask": any query raises g above 0
    free = policy().decide(state(g_des=0.0, confidence=1.0, attempt=2))
    assert free.query is None
    d = policy().decide(state(g_des=0.0, confidence=confidence, attempt=2))
    assert d.forced
    assert name_of(d) == "draw_points"
    assert d.query.is_task_assistive("skewer")
    assert d.explanation["planned"][0] == "draw_points"


def test_low_confidence_with_retries_left_is_not_forced():
    for attempt in (0, 1):
        d = policy().decide(state(g_des=0.0, confidence=0.0, attempt=attempt))
        assert not d.forced
        assert d.query is None


def test_high_confidence_with_no_retries_left_is_not_forced():
    d = policy().decide(state(g_des=0.0, confidence=0.9, attempt=2))
    assert not d.forced
    assert d.query is None


def test_forced_at_tau_r_zero_on_the_first_attempt():
    d = policy().decide(state(g_des=0.0, confidence=0.2, attempt=0, tau_r=0))
    assert d.forced and name_of(d) == "draw_points"


def test_predicted_low_confidence_forces_future_steps_only_without_retries():
    # future step t+1 with predicted confidence 0.1 ≤ τ_c: forced only if τ_r = 0 (the first
    # attempt there is the last)
    d = policy().decide(state(g_des=0.0, predicted_confidence=[0.1] + [None] * 8, tau_r=0))
    assert not d.forced
    assert d.explanation["planned"][1] == "draw_points"
    d = policy().decide(state(g_des=0.0, predicted_confidence=[0.1] + [None] * 8, tau_r=2))
    assert d.explanation["planned"] == [None] * 5


@pytest.mark.parametrize("name", ["empc", "no_workload_cst", "no_engagement_track", "no_fake_queries",
                                  "transparent_empc"])
def test_every_variant_obeys_the_constraint(name):
    p = policy(name)
    for s in random_states(seed=1, n=150):
        d = p.decide(s)
        assert d.forced == s.forced
        if s.forced:
            assert d.query is not None and d.query.is_task_assistive(s.skill)


# ---------------------------------------------------------------- ablations


def test_no_fake_queries_never_asks_an_engagement_only_query():
    full, ablated = policy("empc"), policy("no_fake_queries")
    asked_fake = 0
    for s in random_states(seed=2, n=200):
        d = ablated.decide(s)
        assert d.query is None or not d.query.engagement_only
        assert all(q in (None, "draw_points") for q in d.explanation["planned"])
        asked_fake += name_of(full.decide(s)) == "shape_mcq"
    assert asked_fake > 0  # the full controller does use them in the same states


def test_no_fake_queries_at_low_g_des_asks_the_hard_query_where_empc_asks_the_easy_one():
    assert name_of(policy("empc").decide(state(g_des=0.2))) == "shape_mcq"
    assert name_of(policy("no_fake_queries").decide(state(g_des=0.2))) == "draw_points"


def test_no_engagement_track_asks_only_when_forced():
    p = policy("no_engagement_track")
    for s in random_states(seed=3, n=200):
        d = p.decide(s)
        if s.forced:
            assert name_of(d) == "draw_points"
        else:
            assert d.query is None
        assert all(c == 0.0 for c in d.explanation["engagement_cost"])
    for g_des in (0.0, 0.5, 1.0):
        assert policy("no_engagement_track").decide(state(g_des=g_des)).query is None


def test_no_workload_cst_can_exceed_tau_w():
    history = np.zeros((10, 2))
    history[1] = history[2] = [2.0, 2.0]  # two hard queries in the last two steps: w = 0.2
    s = state(g_des=1.0, tau_w=0.25, history=history)
    d = policy("no_workload_cst").decide(s)
    # a hard query now: w = 0.2 + 0.1 = 0.3 > τ_w, and the ablation does not care
    assert name_of(d) == "draw_points"
    assert d.explanation["predicted_workload"][0] == pytest.approx(0.3)
    assert max(d.explanation["predicted_workload"]) > 0.25
    assert all(c == 0.0 for c in d.explanation["workload_cost"])
    # E-MPC stays within τ_w at this step
    e = policy("empc").decide(s)
    assert e.explanation["predicted_workload"][0] <= 0.25
    assert name_of(e) != "draw_points"


# ---------------------------------------------------------------- the explanation


def test_explanation_is_consistent_and_matches_eq_1_and_eq_3():
    history = np.zeros((10, 2))
    history[0] = [1.0, 1.0]  # an easy query already asked in this step
    history[3] = [2.0, 2.0]
    s = state(t=4, engagement=EngagementState(0.6, 2), history=history, g_des=0.8)
    d = policy().decide(s)
    ex = d.explanation
    L = 5
    for key in ("planned", "engagement_cost", "workload_cost", "predicted_engagement", "predicted_workload"):
        assert len(ex[key]) == L
    assert ex["planned"][0] == name_of(d)
    assert sum(ex["engagement_cost"]) + sum(ex["workload_cost"]) == pytest.approx(ex["cost"], abs=1e-12)
    for g, w, ec, wc in zip(ex["predicted_engagement"], ex["predicted_workload"], ex["engagement_cost"], ex["workload_cost"]):
        assert ec == pytest.approx((0.8 - g) ** 2)
        assert wc == pytest.approx(100.0 * max(0.0, w - 0.5) ** 2)
    # step 0 by eq. 1: age t − t_k = 2, a² = e^{−1} = 0.3678794412
    a2 = math.exp(-1.0)
    impact = {None: None, "shape_mcq": 0.5, "draw_points": 1.0}[ex["planned"][0]]
    g0 = 0.6 * a2 if impact is None else 0.6 * a2 + (1 - a2) * impact
    assert ex["predicted_engagement"][0] == pytest.approx(g0, abs=1e-12)
    # step 0 by eq. 3: 0.025·(1+1) (asked already) + 0.025·(2+2) (lag 3) + the new query
    load = {None: 0.0, "shape_mcq": 2.0, "draw_points": 4.0}[ex["planned"][0]]
    assert ex["predicted_workload"][0] == pytest.approx(0.05 + 0.1 + 0.025 * load, abs=1e-12)


def test_explanation_first_step_hand_computed():
    # g_des = 1, nothing asked yet, g_tk = 0.1 at t_k = 0, t = 1: the hard query is best
    # g = 0.1·e^{−0.5} + (1 − e^{−0.5})·1 = 0.4541224063; w = 0.1
    d = policy().decide(state(g_des=1.0))
    ex = d.explanation
    assert ex["planned"][0] == "draw_points"
    assert ex["predicted_engagement"][0] == pytest.approx(0.4541224063, abs=1e-10)
    assert ex["predicted_workload"][0] == pytest.approx(0.1)
    assert ex["engagement_cost"][0] == pytest.approx((1 - 0.4541224063) ** 2, abs=1e-10)


def test_horizon_is_cut_at_the_end_of_the_task():
    d = policy().decide(state(t=9, T=10, engagement=EngagementState(0.1, 8)))
    assert len(d.explanation["planned"]) == 2
    d = policy().decide(state(t=10, T=10, engagement=EngagementState(0.1, 8)))
    assert len(d.explanation["planned"]) == 1


def test_decision_without_explanation_is_the_same():
    for s in random_states(seed=4, n=50):
        with_ex = policy().decide(s)
        s.explain = False
        without = policy().decide(s)
        assert name_of(without) == name_of(with_ex)
        assert without.forced == with_ex.forced


def test_cached_and_uncached_decisions_agree():
    uncached = get_registry().create("policy", "empc", dict(OPTIONS, cache_size=0))
    cached = policy()
    for s in random_states(seed=5, n=80):
        first = name_of(cached.decide(s))
        assert name_of(cached.decide(s)) == first
        assert name_of(uncached.decide(s)) == first


def test_variant_names():
    assert policy("empc").name == "EMPC"
    assert policy("no_workload_cst").name == "NoWorkloadCst"
    assert policy("no_engagement_track").name == "NoEngagementTrack"
    assert policy("no_fake_queries").name == "NoFakeQueries"
