"""Decision rules on a paired mean difference: the 95 % interval alone decides (docs/model.md)."""

from __future__ import annotations

import pytest

from empc_core.experiments.decision import Rule, classify, decide, tie
from empc_core.experiments.paired import PairedDifference, flipped


def _d(mean, lo, hi, reference=0.8, p=0.5):
    return PairedDifference(30, mean, lo, hi, reference, p)


def test_non_inferiority_is_the_lower_bound_above_minus_the_margin_of_the_reference():
    rule = Rule("non_inferiority", 0.01)  # −1 % of 0.8 = −0.008
    assert decide(rule, _d(-0.001, -0.0079, 0.006)).met
    v = decide(rule, _d(-0.001, -0.0081, 0.006))
    assert not v.met and v.bound == pytest.approx(-0.008)
    # the rank test does not decide: p = 1e-5 beside an interval inside the margin is still met
    assert decide(rule, _d(-0.002, -0.004, -0.0005, p=1e-5)).met
    assert decide(Rule("non_inferiority", 0.01, relative=False), _d(0.0, -0.0099, 0.01)).met


def test_superiority_is_the_lower_bound_above_plus_the_margin():
    assert decide(Rule("superiority"), _d(0.01, 0.0001, 0.02)).met
    # p = 0.999 does not stop an interval that excludes 0, nor p = 1e-4 make one that holds it
    assert decide(Rule("superiority"), _d(0.01, 0.0001, 0.02, p=0.999)).met
    assert not decide(Rule("superiority"), _d(0.01, -0.0001, 0.02, p=1e-4)).met
    assert not decide(Rule("superiority", 0.02), _d(0.03, 0.015, 0.045)).met  # 0.015 < 0.016


def test_the_text_says_which_rule_decided_and_reports_the_rank_test_beside_it():
    text = decide(Rule("non_inferiority", 0.01), _d(-0.0009, -0.0017, -0.0003, reference=0.79, p=0.00034)).text()
    assert text == ("Δ = -0.0009 [-0.0017, -0.0003], lower bound -0.0017 > -0.0079: met (decided by non-inferiority: "
                    "the 95 % interval's lower bound above −1.00% of the reference); the rank test beside it: "
                    "Wilcoxon p = 0.00034")


def test_classify_and_ties():
    assert classify(_d(0.0, 0.0, 0.0, p=1.0), 0.01)[0] == "tie" and tie(_d(0.0, 0.0, 0.0))
    assert not tie(_d(0.0, -0.001, 0.001))
    assert classify(_d(0.01, 0.002, 0.02), 0.01)[0] == "better"
    assert classify(_d(-0.01, -0.02, -0.002), 0.01)[0] == "worse"
    assert classify(_d(-0.001, -0.005, 0.004), 0.01)[0] == "not worse"
    assert classify(_d(-0.001, -0.02, 0.004), 0.01)[0] == "undecided"


def test_flipped_negates_the_interval_and_moves_the_reference():
    d = _d(0.01, 0.002, 0.02, reference=0.8, p=0.03)
    e = flipped(d)
    assert (e.mean, e.lo, e.hi, e.p) == (-0.01, -0.02, -0.002, 0.03) and e.reference == pytest.approx(0.81)


def test_a_bad_rule_is_refused():
    with pytest.raises(ValueError, match="kind must be non_inferiority or superiority, got 'equivalence'"):
        Rule("equivalence")
    with pytest.raises(ValueError, match="the margin must be >= 0, got -0.1"):
        Rule("superiority", -0.1)
