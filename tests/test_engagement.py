"""Engagement dynamics, paper eq. 1 (paper-notes §2)."""

import math

import numpy as np
import pytest

from empc_core.errors import ConfigError
from empc_core.models import EngagementParams, EngagementState, OpenLoopEngagement, engagement_step

A = math.exp(-0.5)  # per-step memory with λ_g = 1/60 s⁻¹ and 30 s per step


@pytest.fixture
def params() -> EngagementParams:
    return EngagementParams(lambda_g=1 / 60, seconds_per_step=30.0, g0=0.1)


def test_step_decay_is_exp_of_minus_lambda_times_step_duration(params):
    # exp(−(1/60)·30) = e^{−0.5} ≈ 0.6065
    assert params.step_decay == pytest.approx(A, rel=1e-15)
    assert EngagementParams(0.01, 10.0, 0.0).step_decay == pytest.approx(math.exp(-0.1))


@pytest.mark.parametrize("impact", [0.0, 0.5, 1.0])
@pytest.mark.parametrize("g0", [0.0, 0.1, 0.9, 1.0])
def test_same_query_every_step_converges_to_its_impact(g0, impact):
    est = OpenLoopEngagement(EngagementParams(1 / 60, 30.0, g0))
    g = [est.observe(t, impact) for t in range(1, 31)]
    # g_n − K = a^n (g_0 − K); a^30 = e^{−15} ≈ 3.1e-7
    assert g[-1] == pytest.approx(impact, abs=1e-6)
    for n, gn in enumerate(g, start=1):
        assert gn - impact == pytest.approx(A**n * (g0 - impact), abs=1e-12)
    # monotone approach from below or above, never overshooting
    diffs = np.array(g) - impact
    assert np.all(np.abs(diffs[1:]) <= np.abs(diffs[:-1]) + 1e-15)
    if g0 != impact:
        assert np.all(diffs * (g0 - impact) >= 0)


def test_first_query_then_decay_hand_computed(params):
    est = OpenLoopEngagement(params)
    # before any query t_k = 0 (task start): g_1 = 0.1·e^{−0.5} ≈ 0.0606530660
    assert est.value(1) == pytest.approx(0.1 * A)
    # query K = 1 at t = 1 (age 1): g_1 = 0.1·0.60653066 + 0.39346934·1 = 0.4541224063
    g1 = est.observe(1, 1.0)
    assert g1 == pytest.approx(0.4541224063, abs=1e-10)
    assert est.state == EngagementState(pytest.approx(0.4541224063, abs=1e-10), 1)
    # no query at t = 2, 3, 4: g_t = g_1·e^{−0.5 (t − 1)}
    assert est.observe(2, None) == pytest.approx(0.2754391627, abs=1e-10)  # ·0.60653066
    assert est.value(3) == pytest.approx(0.1670622970, abs=1e-10)  # ·0.36787944
    assert est.value(4) == pytest.approx(0.1013284052, abs=1e-10)  # ·0.22313016
    assert est.state.t_k == 1  # decay steps do not move t_k
    # query K = 0.5 at t = 4 (age 3): 0.1013284052 + (1 − 0.22313016)·0.5 = 0.4897633252
    assert est.observe(4, 0.5) == pytest.approx(0.4897633252, abs=1e-10)


def test_second_query_in_the_same_step_adds_nothing(params):
    est = OpenLoopEngagement(params)
    g = est.observe(3, 0.5)
    # age 0: a = 1, so g stays whatever the impact
    assert est.observe(3, 1.0) == g
    assert est.observe(3, 0.0) == g
    assert est.state == EngagementState(g, 3)
    assert float(engagement_step(0.3, 0, 1.0, True, A)) == 0.3


def test_engagement_state_at_is_pure_decay():
    s = EngagementState(0.8, 2)
    assert s.at(2, A) == 0.8
    assert s.at(5, A) == pytest.approx(0.8 * math.exp(-1.5))


def test_vectorised_step_equals_scalar_loop():
    rng = np.random.default_rng(7)
    g_tk = rng.uniform(0, 1, (4, 5))
    age = rng.integers(0, 6, (4, 5))
    impact = rng.uniform(0, 1, (4, 5))
    queried = rng.random((4, 5)) < 0.5
    out = engagement_step(g_tk, age, impact, queried, A)
    assert out.shape == (4, 5)
    for i in range(4):
        for j in range(5):
            a = A ** age[i, j]
            expected = a * g_tk[i, j] + ((1 - a) * impact[i, j] if queried[i, j] else 0.0)
            assert out[i, j] == pytest.approx(expected, abs=1e-15)
    # broadcasting: a scalar age and decay over an array of engagements
    b = engagement_step(np.array([0.0, 0.5, 1.0]), 2, 1.0, True, A)
    np.testing.assert_allclose(b, A**2 * np.array([0.0, 0.5, 1.0]) + (1 - A**2))


def test_open_loop_trace_matches_engagement_step():
    est = OpenLoopEngagement(EngagementParams(1 / 60, 30.0, 0.1))
    g_tk, t_k = 0.1, 0
    rng = np.random.default_rng(3)
    for t in range(1, 21):
        impact = float(rng.choice([0.5, 1.0])) if rng.random() < 0.4 else None
        g = est.observe(t, impact)
        if impact is None:
            assert g == pytest.approx(g_tk * A ** (t - t_k), abs=1e-15)
        else:
            expected = float(engagement_step(g_tk, t - t_k, impact, True, A))
            assert g == pytest.approx(expected, abs=1e-15)
            g_tk, t_k = g, t
        assert 0.0 <= g <= 1.0


def test_an_impact_of_any_scalar_type_updates_by_the_very_numbers_of_engagement_step():
    # a simulated person's K(q) is a numpy float (the calibration times their factor): the
    # scalar update gives the bits of eq. 1's vectorised form, as a Python float, as for a float
    rng = np.random.default_rng(4)
    for cast in (float, np.float64, int):
        est = OpenLoopEngagement(EngagementParams(1 / 60, 30.0, 0.1))
        g_tk, t_k = 0.1, 0
        for t in range(1, 16):
            if rng.random() < 0.5:
                continue
            impact = cast(1) if cast is int else cast(rng.uniform(0.0, 1.0))
            g = est.observe(t, impact)
            assert type(g) is float and type(est.state.g_tk) is float
            assert g == float(engagement_step(g_tk, t - t_k, impact, True, A)), (cast, t)
            g_tk, t_k = g, t


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"lambda_g": 0.0}, "engagement.lambda_g"),
        ({"lambda_g": -0.1}, "engagement.lambda_g"),
        ({"lambda_g": float("nan")}, "engagement.lambda_g"),
        ({"seconds_per_step": 0.0}, "engagement.seconds_per_step"),
        ({"seconds_per_step": -30.0}, "engagement.seconds_per_step"),
        ({"g0": 1.5}, "engagement.g0"),
        ({"g0": -0.01}, "engagement.g0"),
    ],
)
def test_params_reject_bad_values_naming_the_field(kwargs, field):
    args = {"lambda_g": 1 / 60, "seconds_per_step": 30.0, "g0": 0.1} | kwargs
    with pytest.raises(ConfigError) as exc:
        EngagementParams(**args)
    msg = str(exc.value)
    assert field in msg
    assert str(next(iter(kwargs.values()))) in msg


def test_params_accept_a_step_shorter_than_a_second():
    p = EngagementParams(lambda_g=1 / 60, seconds_per_step=0.5, g0=0.1)
    assert p.step_decay == pytest.approx(math.exp(-0.5 / 60))

