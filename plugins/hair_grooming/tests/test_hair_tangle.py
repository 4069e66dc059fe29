import numpy as np
import pytest

from empc_hair_grooming.tangle import TangleState


def test_comb_reduces_tangle_by_hand(hair_options):
    o = hair_options().tangle
    state = TangleState(o, {"a": 0.8}, {"a": False})
    # unsprayed, quality 1: 0.8 * (1 - comb_reduction)
    assert state.comb("a", 1.0, snagged=False) == pytest.approx(0.8 * (1 - o.comb_reduction))
    state = TangleState(o, {"a": 0.8}, {"a": True})
    assert state.comb("a", 0.5, snagged=False) == pytest.approx(0.8 * (1 - o.sprayed_reduction * 0.5))
    assert state.sprayed["a"] is False  # combing uses the spray up
    state = TangleState(o, {"a": 0.8}, {"a": False})
    assert state.comb("a", 1.0, snagged=True) == pytest.approx(0.8 * (1 - 0.5 * o.comb_reduction))


def test_spray_and_good_strokes_lower_snag_risk(hair_options):
    o = hair_options().tangle
    state = TangleState(o, {"a": 0.6}, {"a": False})
    dry = state.snag_probability("a", 1.0)
    assert dry == pytest.approx(o.snag_scale * 0.6 * (1 - o.stroke_relief))
    assert state.snag_probability("a", 0.2) > dry
    state.spray("a")
    assert state.snag_probability("a", 1.0) == pytest.approx(dry * o.spray_factor)


def test_smooth_and_draw(hair_options):
    o = hair_options().tangle
    state = TangleState(o, {"a": 0.5}, {"a": False})
    assert state.smooth_snag_probability("a") == pytest.approx(o.smooth_snag_scale * 0.5)
    assert state.smooth("a") == pytest.approx(0.5 * (1 - o.smooth_reduction))
    drawn = TangleState.draw(o, ["a", "b"], np.random.default_rng(0))
    assert all(o.initial[0] <= v <= o.initial[1] for v in drawn.level.values())
