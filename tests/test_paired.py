"""Paired comparisons (empc_core/experiments/paired.py): values worked by hand, the zero rule,
degenerate samples and bad input."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from empc_core.experiments.paired import paired_difference


def test_five_positive_differences_by_hand():
    # d = 1..5: every signed rank positive; the exact two-sided p is 2 · (1/2)^5 = 1/16
    d = paired_difference([2.0, 4.0, 6.0, 8.0, 10.0], [1.0, 2.0, 3.0, 4.0, 5.0])
    assert d.n == 5 and d.mean == pytest.approx(3.0) and d.reference == pytest.approx(3.0)
    assert d.p == pytest.approx(1 / 16)
    assert d.relative == pytest.approx(1.0)
    assert d.lo <= 3.0 <= d.hi and 1.0 <= d.lo and d.hi <= 5.0  # a mean of values in [1, 5]
    assert d.above(0.1) and not d.above(0.05) and not d.below(0.1)


def test_zero_differences_keep_their_ranks():
    # 40 pairs that came out the same and 20 that differ: Pratt's rule ranks the zeros with the
    # others (the statistic then sums the signed ranks of the pairs that differ); dropping them
    # first would rank the 20 among themselves and give another p
    rng = np.random.default_rng(0)
    b = np.full(60, 0.5)
    a = b + np.r_[np.zeros(40), rng.normal(-0.01, 0.02, 20)]
    d = paired_difference(a, b)
    assert d.n == 60
    assert d.p == pytest.approx(stats.wilcoxon(a - b, zero_method="pratt").pvalue)
    assert d.p != pytest.approx(stats.wilcoxon(a - b, zero_method="wilcox").pvalue)


def test_identical_samples_give_p_1_and_a_point_interval():
    x = np.array([0.8, 0.7, 0.9])
    d = paired_difference(x, x)
    assert (d.mean, d.lo, d.hi, d.p) == (0.0, 0.0, 0.0, 1.0)
    assert not d.below(0.05) and not d.above(0.05)
    same_shift = paired_difference(x - 0.1, x)  # every difference the same, not 0
    assert same_shift.lo == same_shift.hi == pytest.approx(-0.1) and same_shift.below(0.5)


def test_the_interval_is_the_same_every_time_and_covers_the_mean():
    rng = np.random.default_rng(1)
    b = rng.uniform(0.6, 0.9, 40)
    a = b - 0.01 + rng.normal(0.0, 0.02, 40)
    first, again = paired_difference(a, b), paired_difference(a, b)
    assert first == again
    assert first.lo < first.mean < first.hi and first.mean == pytest.approx(float(np.mean(a - b)))


def test_unpaired_or_empty_samples_are_refused():
    with pytest.raises(ValueError, match="same length"):
        paired_difference([1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="no pairs"):
        paired_difference([], [])


@pytest.mark.parametrize("zero_method", ["pratt", "wilcox"])
def test_the_signed_rank_test_is_scipys_bit_for_bit_with_ties_and_zeros_among_few_pairs(zero_method):
    # the vectorised permutation test (at most 13 pairs with ties or zeros) and every other case
    # give exactly scipy.stats.wilcoxon's statistic and p (two-sided), for differences and for
    # pairs of Likert answers
    import warnings

    from empc_core.signed_rank import signed_rank_test

    rng = np.random.default_rng(3)
    cases = [(np.array([0.0, 1.0]), None), (np.array([0.0, 0.0, 2.0, -2.0]), None),
             (np.array([1.0, 1.0, 1.0, -1.0, 0.0]), None),
             (np.array([1.0, -1.0, 2.0, 3.0, -4.5, 6.0, 7.0, 8.0]), None)]  # (the last: tied only in |d|)
    for n in (*range(1, 11), 14, 16):
        for decimals in (0, 1, 3):
            cases.append((np.round(rng.normal(size=n), decimals), None))
        zeros = np.round(rng.normal(size=n), 1)
        zeros[: n // 2] = 0.0
        cases.append((zeros, None))
        cases.append((rng.integers(1, 8, size=n), rng.integers(1, 8, size=n)))  # 7-point answers, paired
    compared = 0
    for x, y in cases:
        d = x if y is None else x - y
        if np.all(d == d[0]) or (zero_method == "wilcox" and not np.any(d)):
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            reference = stats.wilcoxon(x, y, zero_method=zero_method, alternative="two-sided")
        assert signed_rank_test(x, y, zero_method) == (float(reference.statistic), float(reference.pvalue)), (x, y)
        compared += 1
    assert compared >= 50
