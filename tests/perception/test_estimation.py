"""The skill estimator wrapper: N passes, the mean is the action, the variance the uncertainty,
and the paper's confidence rule."""

from __future__ import annotations

import math

import numpy as np
import pytest

from empc_core.perception import (Estimate, EstimateRequest, ExampleEstimator, ExampleEstimatorOptions, Prediction, SimulatedEstimator,
                                  SimulatedTruth, assess, estimate)

CROP = np.zeros((64, 64, 3), np.uint8)


class Noisy:
    """A stochastic predictor: a point near (30, 20) and an angle near 0.3 rad."""

    name = "noisy"

    def predict(self, request, rng):
        return Prediction(np.array([[30.0, 20.0]]) + rng.normal(0, 2.0, (1, 2)), 0.3 + rng.normal(0, 0.2))


def test_mean_and_variance_equal_a_direct_computation_over_the_same_passes():
    request = EstimateRequest(CROP, None, "skewer", "skewer the item", points=1, angle=True)
    got = estimate(Noisy(), request, 16, np.random.default_rng(7))
    rng = np.random.default_rng(7)
    passes = [Noisy().predict(request, rng) for _ in range(16)]
    us = [p.points[0][0] for p in passes]
    vs = [p.points[0][1] for p in passes]
    mu, mv = sum(us) / 16, sum(vs) / 16
    var = sum((u - mu) ** 2 + (v - mv) ** 2 for u, v in zip(us, vs)) / 16
    s = sum(math.sin(2 * p.angle) for p in passes) / 16
    c = sum(math.cos(2 * p.angle) for p in passes) / 16
    mean_angle = 0.5 * math.atan2(s, c)
    dev = [((p.angle - mean_angle + math.pi / 2) % math.pi) - math.pi / 2 for p in passes]
    assert got.point_passes.shape == (16, 1, 2)
    assert got.points[0] == pytest.approx([mu, mv], abs=1e-12)
    assert got.point_variance == pytest.approx(var, rel=1e-12)
    assert got.angle == pytest.approx(mean_angle, abs=1e-12)
    assert got.angle_variance == pytest.approx(sum(d * d for d in dev) / 16, rel=1e-12)


def test_the_angle_mean_is_taken_modulo_pi():
    class Flip:
        def __init__(self):
            self.k = 0

        def predict(self, request, rng):
            self.k += 1
            return Prediction(np.zeros((1, 2)), math.pi / 2 - 0.05 if self.k % 2 else -math.pi / 2 + 0.05)

    got = estimate(Flip(), EstimateRequest(CROP, None, "skewer", ""), 4, np.random.default_rng(0))
    # ±(π/2 − 0.05) are 0.1 rad apart modulo π: the mean is ±π/2, the variance 0.05²
    assert abs(abs(got.angle) - math.pi / 2) < 1e-9
    assert got.angle_variance == pytest.approx(0.05 ** 2)


def test_a_prediction_of_the_wrong_shape_is_refused_naming_the_estimator():
    class Bad:
        name = "bad"

        def predict(self, request, rng):
            return Prediction(np.zeros((3, 2)), 0.0)

    with pytest.raises(ValueError, match=r"^skill estimator 'bad': each prediction must have 2 point\(s\) \(u, v\)$"):
        estimate(Bad(), EstimateRequest(CROP, None, "scoop", "", points=2, angle=False), 16, np.random.default_rng(0))


def test_a_skill_with_an_angle_needs_one_in_every_pass():
    class NoAngle:
        name = "no_angle"

        def predict(self, request, rng):
            return Prediction(np.zeros((1, 2)))

    with pytest.raises(ValueError, match=r"skill 'skewer' needs a finite angle in every pass"):
        estimate(NoAngle(), EstimateRequest(CROP, None, "skewer", ""), 16, np.random.default_rng(0))


def _est(pv, av):
    return Estimate(np.zeros((2, 1, 2)), None, np.zeros((1, 2)), None if av is None else 0.0, pv, av)


@pytest.mark.parametrize("pv, av, in_mask, confident", [
    (1.0, 0.01, [True], True),       # at the thresholds: confident
    (1.0001, 0.01, [True], False),   # point variance over
    (1.0, 0.0101, [True], False),    # angle variance over
    (0.5, 0.005, [False], False),    # a point off the mask (skewer, scoop)
    (0.5, None, [True, False], False),
    (0.5, 0.005, None, True),        # twirl: no mask check
])
def test_the_papers_rule(pv, av, in_mask, confident):
    a = assess(_est(pv, av), 1.0, 0.01, None if in_mask is None else np.array(in_mask))
    assert a.confident is confident
    assert a.in_mask == (None if in_mask is None else all(in_mask))


def test_the_simulated_estimator_refuses_a_request_without_the_simulations_truth():
    with pytest.raises(ValueError, match="needs the simulation's ideal action"):
        estimate(SimulatedEstimator(), EstimateRequest(CROP, None, "skewer", ""), 16, np.random.default_rng(0))


def test_the_simulated_estimator_draws_in_the_order_the_feeding_domain_always_did():
    truth = SimulatedTruth(np.array([[0.01, -0.02]]), 0.4, 0.003, 0.002, 0.05, 0.04)
    got = estimate(SimulatedEstimator(), EstimateRequest(CROP, None, "skewer", "", truth=truth), 16,
                   np.random.default_rng(11))
    rng = np.random.default_rng(11)
    view = math.exp(rng.normal(0.0, 0.35))
    shared = rng.normal(0.0, 0.003, (1, 2))
    points = truth.points + view * (shared + rng.normal(0.0, 0.002, (16, 1, 2)))
    angles = 0.4 + view * (rng.normal(0.0, 0.05) + rng.normal(0.0, 0.04, 16))
    assert np.array_equal(got.point_passes, points) and np.array_equal(got.angle_passes, angles)


def test_the_example_estimator_predicts_on_the_mask_with_a_spread():
    mask = np.zeros((64, 64), bool)
    mask[20:30, 10:50] = True  # a long piece, side to side
    request = EstimateRequest(CROP, mask, "skewer", "skewer the carrot")
    got = estimate(ExampleEstimator(ExampleEstimatorOptions(across=("skewer",))), request, 16, np.random.default_rng(1))
    assert got.points[0] == pytest.approx([30.0, 25.0], abs=1.0)
    assert abs(abs(got.angle) - math.pi / 2) < 0.1  # the fork across the piece: up and down
    # a pass keeps ~10 % of the 400 pixels: the centre's variance ≈ (40²/12 + 10²/12) / 40 · (1 − 0.1) ≈ 3.2 px²
    assert 1.5 < got.point_variance < 6.0
    scoop = estimate(ExampleEstimator(), EstimateRequest(CROP, mask, "scoop", "", points=2, angle=False), 16,
                     np.random.default_rng(1))
    assert scoop.points[:, 1] == pytest.approx([25.0, 25.0], abs=1.0)
    assert abs(scoop.points[0, 0] - scoop.points[1, 0]) == pytest.approx(20.0, abs=2.0)
