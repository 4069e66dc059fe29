import numpy as np

from empc_assembly.options import AssemblyOptions
from empc_assembly.perception import PoseEstimator, VarianceConfidence


def _setup(**kind_overrides):
    o = AssemblyOptions.model_validate({"perception": {"view_sigma": 0.0}})
    kind = o.part_kinds["bracket"].model_copy(update=kind_overrides)
    return o, kind


def test_variance_grows_with_noise_and_matches_the_spread():
    o, _ = _setup()
    est = PoseEstimator(o.perception)
    rng = np.random.default_rng(0)
    variances = []
    for spread in (0.0005, 0.001, 0.002, 0.004):
        _, kind = _setup(spread_m=spread, yaw_spread_rad=spread * 10)
        v = np.mean([est.estimate([0.5, 0.0], 0.0, kind, "align", rng).point_variance for _ in range(200)])
        k = o.perception.estimates
        assert abs(v - 2 * spread**2 * (k - 1) / k) < 0.15 * 2 * spread**2  # E[var] of K draws, 2 axes
        variances.append(v)
    assert np.all(np.diff(variances) > 0)


def test_mean_is_near_truth_and_shapes():
    o, kind = _setup(bias_m=0.0)
    e = PoseEstimator(o.perception).estimate([0.4, 0.1], 0.2, kind, "pick", np.random.default_rng(1))
    assert e.members_xy.shape == (o.perception.estimates, 2) and e.members_yaw.shape == (o.perception.estimates,)
    assert np.linalg.norm(e.xy - [0.4, 0.1]) < 3 * kind.spread_m
    assert abs(e.yaw - 0.2) < 3 * kind.yaw_spread_rad


def test_binary_confidence_from_the_thresholds():
    o, kind = _setup()
    conf = VarianceConfidence(o.perception)
    est = PoseEstimator(o.perception)
    _, quiet = _setup(spread_m=0.0002, yaw_spread_rad=0.005)
    _, noisy = _setup(spread_m=0.01)
    _, noisy_yaw = _setup(spread_m=0.0002, yaw_spread_rad=0.5)
    rng = np.random.default_rng(2)
    assert conf.confident(est.estimate([0.5, 0], 0, quiet, "align", rng)) is True
    assert conf.confident(est.estimate([0.5, 0], 0, noisy, "align", rng)) is False
    assert conf.confident(est.estimate([0.5, 0], 0, noisy_yaw, "align", rng)) is False  # keyed: yaw counts
    unkeyed = noisy_yaw.model_copy(update={"keyed": False})
    assert conf.confident(est.estimate([0.5, 0], 0, unkeyed, "align", rng)) is True


def test_same_draws_give_the_same_estimate():
    o, kind = _setup()
    est = PoseEstimator(o.perception)
    a = est.estimate([0.5, 0], 0, kind, "insert", np.random.default_rng(5))
    b = est.estimate([0.5, 0], 0, kind, "insert", np.random.default_rng(5))
    assert np.array_equal(a.members_xy, b.members_xy)
