"""The four metrics of the paper's simulation study (section VII, paper-notes §6)."""

import math

import numpy as np
import pytest

from empc_core.metrics import (
    METRIC_NAMES,
    Metrics,
    compute_metrics,
    engagement_accuracy,
    satisfaction,
    skill_success,
    workload_compliance,
)

# one hand-made trace of T = 4 steps
G = np.array([0.5, 0.7, 0.2, 0.4])
W = np.array([0.1, 0.5, 0.6, 0.3])
SUCCESS = np.array([True, True, True, False])
G_DES, TAU_W = 0.5, 0.5


def test_skill_success_is_the_fraction_of_successful_steps():
    assert skill_success(SUCCESS) == pytest.approx(0.75)
    assert skill_success(np.ones(10, dtype=bool)) == 1.0
    assert skill_success(np.zeros(3, dtype=bool)) == 0.0
    assert skill_success([1, 0, 0]) == pytest.approx(1 / 3)


def test_engagement_accuracy_is_one_minus_rmse():
    # errors 0, 0.2, −0.3, −0.1 → mean square (0 + 0.04 + 0.09 + 0.01)/4 = 0.035
    # 1 − √0.035 = 1 − 0.1870829 = 0.8129171
    assert engagement_accuracy(G, G_DES) == pytest.approx(1 - math.sqrt(0.035))
    assert engagement_accuracy(G, G_DES) == pytest.approx(0.8129171, abs=1e-7)
    assert engagement_accuracy(np.full(5, 0.8), 0.8) == pytest.approx(1.0)
    # RMSE, not mean absolute error: errors 0 and 1 give 1 − √0.5, not 0.5
    assert engagement_accuracy(np.array([0.0, 1.0]), 0.0) == pytest.approx(1 - math.sqrt(0.5))


def test_engagement_accuracy_with_a_per_step_g_des():
    # g_des lowered to 0.3 from step 3: errors 0, 0.2, −0.1, 0.1 → mean square 0.015
    g_des = np.array([0.5, 0.5, 0.3, 0.3])
    assert engagement_accuracy(G, g_des) == pytest.approx(1 - math.sqrt(0.015))


def test_workload_compliance_counts_w_equal_to_tau_w_as_compliant():
    # 0.1 ✓, 0.5 ✓ (= τ_w), 0.6 ✗, 0.3 ✓
    assert workload_compliance(W, TAU_W) == pytest.approx(0.75)
    assert workload_compliance(np.array([0.5, 0.5]), 0.5) == 1.0
    assert workload_compliance(np.array([0.5000001]), 0.5) == 0.0


def test_satisfaction_zero_rule():
    # s = 1 − |g − g_des| when w ≤ τ_w and the step succeeded, else 0:
    # step 1: 1 − 0 = 1; step 2: 1 − 0.2 = 0.8 (w = τ_w counts); step 3: w = 0.6 > τ_w → 0;
    # step 4: failed → 0; mean = 1.8 / 4 = 0.45
    assert satisfaction(G, W, G_DES, TAU_W, SUCCESS) == pytest.approx(0.45)
    # it is the absolute error, not the square: g = 0.2 for g_des = 0.5 gives 0.7
    assert satisfaction(np.array([0.2]), np.array([0.0]), 0.5, 0.5, np.array([True])) == pytest.approx(0.7)
    # every step violated or failed: 0
    assert satisfaction(G, np.ones(4), G_DES, TAU_W, np.ones(4, dtype=bool)) == 0.0
    assert satisfaction(G, np.zeros(4), G_DES, TAU_W, np.zeros(4, dtype=bool)) == 0.0


def test_metrics_are_vectorised_over_rollouts():
    g = np.stack([G, np.full(4, 0.5)])
    w = np.stack([W, np.zeros(4)])
    s = np.stack([SUCCESS, np.ones(4, dtype=bool)])
    np.testing.assert_allclose(skill_success(s), [0.75, 1.0])
    np.testing.assert_allclose(engagement_accuracy(g, G_DES), [1 - math.sqrt(0.035), 1.0])
    np.testing.assert_allclose(workload_compliance(w, TAU_W), [0.75, 1.0])
    np.testing.assert_allclose(satisfaction(g, w, G_DES, TAU_W, s), [0.45, 1.0])


def test_compute_metrics_of_one_rollout():
    m = compute_metrics(engagement=G, workload=W, g_des=np.full(4, G_DES), tau_w=np.full(4, TAU_W), success=SUCCESS)
    assert isinstance(m, Metrics)
    assert m.skill_success == pytest.approx(0.75)
    assert m.engagement_acc == pytest.approx(1 - math.sqrt(0.035))
    assert m.workload_compliance == pytest.approx(0.75)
    assert m.satisfaction == pytest.approx(0.45)
    d = m.as_dict()
    assert tuple(d) == METRIC_NAMES
    assert all(isinstance(v, float) for v in d.values())


def test_success_may_be_given_as_numbers():
    # 1.0 / 0.0 (e.g. read back from a CSV) count like True / False
    assert satisfaction(np.array([0.5, 0.5]), np.zeros(2), 0.5, 0.5, np.array([1.0, 0.0])) == pytest.approx(0.5)
    assert skill_success(np.array([1.0, 0.0, 1.0])) == pytest.approx(2 / 3)


def test_a_workload_that_equals_the_limit_up_to_rounding_complies():
    from empc_core.metrics import WORKLOAD_TOLERANCE, satisfaction, workload_compliance

    w = 0.0
    for _ in range(20):  # twenty loads of 0.025: 0.5 on paper, 0.5000000000000001 in floating point
        w += 0.025
    assert w > 0.5
    assert workload_compliance(np.array([w, 0.5 + 1e-6, 0.4]), 0.5) == pytest.approx(2 / 3)
    assert WORKLOAD_TOLERANCE < 1e-6  # a real excess still counts
    s = satisfaction(np.array([0.5, 0.5]), np.array([w, 0.5 + 1e-6]), 0.5, 0.5, np.array([True, True]))
    assert s == pytest.approx(0.5)  # the first step scores 1, the second 0
