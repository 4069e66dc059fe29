"""Linear workload model, paper eq. 3 (paper-notes §3)."""

import numpy as np
import pytest

from empc_core.errors import ConfigError
from empc_core.models import WorkloadModel, WorkloadTracker

HARD = [2.0, 2.0]  # draw_points
EASY = [1.0, 1.0]  # shape_mcq


@pytest.fixture
def default_model() -> WorkloadModel:
    # H = 10, w_j = [0.025, 0.025] for every lag, no bias
    return WorkloadModel(np.full((10, 2), 0.025))


def trace(model: WorkloadModel, asked: dict[int, list], steps: int) -> list[float]:
    """``w_t`` for t = 1..steps, with ``asked[t]`` the queries of step t."""
    tracker = WorkloadTracker(model)
    out = []
    for t in range(1, steps + 1):
        for q in asked.get(t, []):
            tracker.add(q)
        out.append(tracker.current())
        assert tracker.current() == pytest.approx(float(model.workload(tracker.history())), abs=1e-15)
        tracker.advance()
    return out


def test_default_kernel_properties(default_model):
    assert default_model.horizon == 10
    assert default_model.is_constant
    assert default_model.bias == 0.0
    assert not WorkloadModel(np.array([[0.1, 0.1], [0.05, 0.05]])).is_constant


def test_one_hard_query_adds_a_tenth_for_exactly_ten_steps(default_model):
    # 0.025·2 + 0.025·2 = 0.10 at lags 0..9, nothing from lag 10 on
    w = trace(default_model, {3: [HARD]}, 15)
    np.testing.assert_allclose(w[:2], 0.0)
    np.testing.assert_allclose(w[2:12], 0.10, atol=1e-15)
    np.testing.assert_allclose(w[12:], 0.0)


def test_one_easy_query_adds_five_hundredths(default_model):
    # 0.025·1 + 0.025·1 = 0.05
    w = trace(default_model, {1: [EASY]}, 11)
    np.testing.assert_allclose(w[:10], 0.05, atol=1e-15)
    assert w[10] == 0.0


def test_queries_add_up_within_a_step_and_across_steps(default_model):
    # step 1: hard + easy = 0.15; step 2 adds another hard: 0.25 until step 10,
    # then the step-1 queries fall out at step 11: 0.10, and the step-2 query at step 12: 0
    w = trace(default_model, {1: [HARD, EASY], 2: [HARD]}, 12)
    assert w[0] == pytest.approx(0.15)
    np.testing.assert_allclose(w[1:10], 0.25)
    assert w[10] == pytest.approx(0.10)
    assert w[11] == pytest.approx(0.0)


def test_ten_hard_queries_in_a_row_reach_full_workload(default_model):
    # the calibration anchor: 100% ≈ ten drawing queries in five minutes (ten steps)
    w = trace(default_model, {t: [HARD] for t in range(1, 11)}, 10)
    np.testing.assert_allclose(w, 0.10 * np.arange(1, 11))


def test_general_per_lag_kernel_hand_computed():
    model = WorkloadModel(np.array([[0.3, 0.1], [0.2, 0.0], [0.05, 0.05]]), bias=0.05)
    history = np.array([[1.0, 2.0], [0.0, 1.0], [2.0, 0.0]])  # newest first
    # lag 0: 0.3·1 + 0.1·2 = 0.5; lag 1: 0.2·0 + 0·1 = 0; lag 2: 0.05·2 + 0.05·0 = 0.1; + 0.05
    assert float(model.workload(history)) == pytest.approx(0.65)
    # a longer history ignores lags ≥ H; a shorter one treats missing lags as 0
    longer = np.vstack([history, [[9.0, 9.0]]])
    assert float(model.workload(longer)) == pytest.approx(0.65)
    assert float(model.workload(history[:1])) == pytest.approx(0.55)
    # batched histories
    batch = np.stack([history, np.zeros((3, 2)), np.ones((3, 2))])
    np.testing.assert_allclose(model.workload(batch), [0.65, 0.05, 0.05 + 0.4 + 0.2 + 0.1])


def test_general_kernel_through_the_tracker():
    model = WorkloadModel(np.array([[0.3, 0.1], [0.2, 0.0], [0.05, 0.05]]))
    # q_1 = [2, 2] at t=1, nothing at t=2, [1, 1] at t=3
    # w_1 = 0.3·2 + 0.1·2 = 0.8
    # w_2 = 0.2·2 + 0 = 0.4
    # w_3 = (0.3 + 0.1)·1 + 0 + 0.05·2 + 0.05·2 = 0.6
    # w_4 = 0.2·1 + 0 (q_1 is at lag 3 ≥ H) = 0.2
    # w_5 = 0.05·1 + 0.05·1 = 0.1; w_6 = 0
    w = trace(model, {1: [HARD], 3: [EASY]}, 6)
    np.testing.assert_allclose(w, [0.8, 0.4, 0.6, 0.2, 0.1, 0.0], atol=1e-15)


def test_bias_is_added_at_every_step():
    model = WorkloadModel(np.full((3, 2), 0.025), bias=0.2)
    w = trace(model, {1: [HARD]}, 5)
    np.testing.assert_allclose(w, [0.3, 0.3, 0.3, 0.2, 0.2])
    assert float(model.workload(np.zeros((3, 2)))) == pytest.approx(0.2)


def test_workload_is_not_clipped_by_the_model(default_model):
    # clipping to [0, 1] is the reporter's job, not the model's
    w = trace(default_model, {1: [HARD] * 12}, 1)
    assert w[0] == pytest.approx(1.2)


def test_history_shape_and_order(default_model):
    tracker = WorkloadTracker(default_model)
    h = tracker.history()
    assert h.shape == (10, 2)
    assert not h.any()
    tracker.add(HARD)
    tracker.advance()
    tracker.add(EASY)
    tracker.add(EASY)
    h = tracker.history()
    assert h.shape == (10, 2)
    np.testing.assert_array_equal(h[0], [2.0, 2.0])  # current step: two easy queries summed
    np.testing.assert_array_equal(h[1], [2.0, 2.0])  # the previous step's hard query
    assert not h[2:].any()
    with pytest.raises(ValueError):
        h[0, 0] = 5.0  # read-only
    tracker.advance()
    np.testing.assert_array_equal(tracker.history()[:3], [[0, 0], [2, 2], [2, 2]])


def test_history_keeps_only_h_steps():
    model = WorkloadModel(np.full((3, 2), 0.025))
    tracker = WorkloadTracker(model)
    for t in range(1, 6):
        tracker.add([t, 0])
        tracker.advance()
    tracker.add([6, 0])
    np.testing.assert_array_equal(tracker.history(), [[6, 0], [5, 0], [4, 0]])


@pytest.mark.parametrize(
    "kernel",
    [np.array([[0.1, -0.01]]), np.full((3, 2), -0.025)],
)
def test_model_rejects_negative_weights(kernel):
    with pytest.raises(ConfigError, match="workload.weights must be ≥ 0"):
        WorkloadModel(kernel)


@pytest.mark.parametrize(
    "kernel, shape",
    [
        (np.full(10, 0.025), "(10,)"),
        (np.full((10, 3), 0.025), "(10, 3)"),
        (np.zeros((0, 2)), "(0, 2)"),
        (np.full((2, 2, 2), 0.025), "(2, 2, 2)"),
    ],
)
def test_model_rejects_bad_shapes(kernel, shape):
    with pytest.raises(ConfigError) as exc:
        WorkloadModel(kernel)
    assert "shape (H, 2)" in str(exc.value)
    assert shape in str(exc.value)


def test_kernel_is_frozen(default_model):
    with pytest.raises(ValueError):
        default_model.kernel[0, 0] = 1.0


def test_the_two_load_components_have_their_own_weights():
    # w_j = [0.1, 0.0]: only q_d counts. A query [2, 0] adds 0.2, a query [0, 2] adds nothing.
    model = WorkloadModel(np.array([[0.1, 0.0], [0.05, 0.0]]))
    for q, expected in (([2.0, 0.0], [0.2, 0.1, 0.0]), ([0.0, 2.0], [0.0, 0.0, 0.0])):
        tracker = WorkloadTracker(model)
        tracker.add(q)
        seen = []
        for _ in range(3):
            seen.append(tracker.current())
            assert float(model.workload(tracker.history())) == pytest.approx(seen[-1], abs=1e-15)
            tracker.advance()
        assert seen == pytest.approx(expected, abs=1e-15)


def test_a_kernel_given_as_lists_becomes_a_frozen_float_array():
    model = WorkloadModel([[0.025, 0.025]] * 3)
    assert isinstance(model.kernel, np.ndarray) and model.kernel.dtype == float and model.horizon == 3
    with pytest.raises(ValueError):
        model.kernel[0, 0] = 1.0


def test_negative_weights_are_refused_with_the_reason():
    with pytest.raises(ConfigError) as exc:
        WorkloadModel(np.array([[0.1, -0.01]]))
    assert str(exc.value) == "workload.weights must be ≥ 0 (a query never lowers workload)"
