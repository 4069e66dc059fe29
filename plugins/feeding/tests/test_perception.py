"""The skill-parameter estimator (Monte-Carlo-dropout passes) and the binary confidence."""

import dataclasses

import numpy as np
import pytest

from empc_core.domain import Attempt, TaskStep
from empc_feeding.acquisition import Action, ideal_action
from empc_feeding.perception import EstimatorConfidence, PerceptionOptions, SkillEstimator

OPTIONS = PerceptionOptions(passes=16, view_sigma=0.0, max_point_variance_m2=1e-5, max_angle_variance_rad2=0.01,
                            mask_check=("skewer", "scoop"))


def estimate(domain, item_name, seed=0, options=OPTIONS, **food_changes):
    item = domain.plate.item(item_name)
    food = domain.options.food_types[item.food].model_copy(update=food_changes)
    ideal = ideal_action(item, item.skill, domain.options.acquisition)
    return SkillEstimator(options).estimate(ideal, item.skill, food, domain.crops[item_name],
                                            np.random.default_rng(seed))


def attempt_with(perception) -> Attempt:
    return Attempt(TaskStep(1, perception.skill), 0, observation=perception)


@pytest.mark.parametrize("item, points, has_angle", [("turkey", 1, True), ("mashed_potato", 2, False),
                                                      ("noodles", 1, True)])
def test_sixteen_passes_their_mean_is_the_action(thanksgiving, item, points, has_angle):
    p = estimate(thanksgiving, item)
    assert p.point_passes.shape == (16, points, 2)
    assert np.allclose(p.action.points, p.point_passes.mean(axis=0))
    assert p.point_variance == pytest.approx(np.mean(np.sum((p.point_passes - p.action.points) ** 2, axis=-1)))
    assert (p.angle_passes is not None and p.angle_passes.shape == (16,)) == has_angle
    assert (p.angle_variance is not None) == has_angle


def test_the_number_of_passes_is_configurable(thanksgiving):
    assert estimate(thanksgiving, "turkey", options=OPTIONS.model_copy(update={"passes": 4})).point_passes.shape == (4, 1, 2)


def test_variance_grows_with_the_food_s_dropout_noise(thanksgiving):
    variances = [np.mean([estimate(thanksgiving, "turkey", seed, dropout_m=d, angle_dropout_rad=d * 40).point_variance
                          for seed in range(20)]) for d in (0.001, 0.002, 0.004)]
    assert variances[0] < variances[1] < variances[2]
    # Two axes, 16 passes: E[variance] = 2 · (15/16) · dropout².
    assert variances[1] == pytest.approx(2 * 15 / 16 * 0.002**2, rel=0.15)
    angles = [np.mean([estimate(thanksgiving, "turkey", seed, angle_dropout_rad=a).angle_variance for seed in range(20)])
              for a in (0.02, 0.08)]
    assert angles[0] < angles[1]


def test_the_shared_bias_is_not_averaged_away(thanksgiving):
    errors = [np.linalg.norm(estimate(thanksgiving, "turkey", seed, bias_m=0.004, dropout_m=0.0).action.points
                             - thanksgiving.plate.item("turkey").pose[:2]) for seed in range(200)]
    # |b| of a 2-D Gaussian with 4 mm per axis: mean 4 mm · sqrt(π/2).
    assert np.mean(errors) == pytest.approx(0.004 * np.sqrt(np.pi / 2), rel=0.1)


def test_the_mean_angle_is_taken_modulo_pi(thanksgiving):
    p = estimate(thanksgiving, "green_beans", angle_bias_rad=0.0, angle_dropout_rad=0.01)
    ideal = ideal_action(thanksgiving.plate.item("green_beans"), "skewer", thanksgiving.options.acquisition)
    assert abs(((p.action.angle - ideal.angle + np.pi / 2) % np.pi) - np.pi / 2) < 0.02
    assert p.angle_variance < 1e-3


def test_confidence_is_binary_and_reads_only_the_observation(thanksgiving):
    model = EstimatorConfidence(OPTIONS)
    values = {model.confidence(attempt_with(estimate(thanksgiving, "stuffing", seed)), np.random.default_rng(0))
              for seed in range(40)}
    assert values == {0.0, 1.0}


def test_low_variance_inside_the_mask_is_confident(thanksgiving):
    p = estimate(thanksgiving, "turkey", bias_m=0.0, dropout_m=0.0005, angle_dropout_rad=0.01)
    a = EstimatorConfidence(OPTIONS).assess(p)
    assert a.point_variance_ok and a.angle_variance_ok and a.in_mask and a.confident


@pytest.mark.parametrize("change", [{"dropout_m": 0.01}, {"angle_dropout_rad": 0.5}])
def test_high_variance_is_not_confident(thanksgiving, change):
    p = estimate(thanksgiving, "turkey", bias_m=0.0, **{"dropout_m": 0.0005, "angle_dropout_rad": 0.01, **change})
    assert not EstimatorConfidence(OPTIONS).assess(p).confident


def test_a_point_outside_the_mask_is_not_confident_for_skewer_and_scoop(thanksgiving):
    model = EstimatorConfidence(OPTIONS)
    p = estimate(thanksgiving, "turkey", bias_m=0.0, dropout_m=0.0005, angle_dropout_rad=0.01)
    off = dataclasses.replace(p, action=Action(p.action.points + [0.04, 0.0], p.action.angle))
    assessment = model.assess(off)
    assert assessment.point_variance_ok and assessment.in_mask is False and not assessment.confident
    scoop = estimate(thanksgiving, "mashed_potato", bias_m=0.0, dropout_m=0.0005)
    start, end = scoop.action.points
    assert model.assess(scoop).confident
    assert not model.assess(dataclasses.replace(scoop, action=Action.scoop(start, end + [0.0, 0.05]))).confident


def test_twirl_has_no_mask_check(thanksgiving):
    p = estimate(thanksgiving, "noodles", bias_m=0.0, dropout_m=0.0005, angle_dropout_rad=0.01)
    off = dataclasses.replace(p, action=Action(p.action.points + [0.2, 0.0], p.action.angle))
    assessment = EstimatorConfidence(OPTIONS).assess(off)
    assert assessment.in_mask is None and assessment.confident
