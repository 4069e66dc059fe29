"""The two-sided Wilcoxon signed-rank test, exactly ``scipy.stats.wilcoxon``'s and faster where
scipy is slow (few pairs with ties or zeros): paired comparisons of methods
(:mod:`empc_core.experiments.paired`) and of a study's conditions (:mod:`empc_core.study.analysis`)."""

from __future__ import annotations

import warnings

import numpy as np

__all__ = ["signed_rank_test"]

#: At most this many pairs with ties or zero differences, ``scipy.stats.wilcoxon`` (``method="auto"``)
#: takes its p from a permutation test over all ``2^n`` sign flips (scipy's ``_wilcoxon_nd``).
_PERMUTATION_PAIRS = 13


def signed_rank_test(x, y=None, zero_method: str = "pratt") -> tuple[float, float]:
    """The two-sided Wilcoxon signed-rank test of ``d = x − y`` (or of ``x``): ``(statistic, p)``,
    exactly those of ``scipy.stats.wilcoxon(x, y, zero_method=zero_method)``.

    With ties or zeros among at most 13 pairs scipy takes the p from ``permutation_test`` over
    every sign flip with a statistic it does not vectorise (185 ms at 10 pairs, 1.5 s at 13: a
    comparison at 10 rollouts spent a sixth of its time there, a study's analysis of 12
    participants a third). That case is the same ``permutation_test`` of the same statistic
    (``r_+``, the sum of the ranks of ``|d|`` where ``d > 0``; under ``"wilcox"`` the zeros left
    out, which every sign flip leaves as they are) vectorised: the same null distribution (sums
    of half-integer ranks, exact in any order), hence the same p (``tests/test_paired.py`` checks
    it bit for bit)."""
    from scipy import stats

    d = np.asarray(x, dtype=float) if y is None else np.asarray(x, dtype=float) - np.asarray(y, dtype=float)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # (the normal approximation with ties says so)
        ranked = d[d != 0] if zero_method == "wilcox" else d
        if d.size <= _PERMUTATION_PAIRS and ranked.size >= 2 and (
                np.any(d == 0) or np.unique(np.abs(d)).size < d.size):
            statistic = stats.wilcoxon(d, zero_method=zero_method, method="asymptotic").statistic
            p = stats.permutation_test((ranked,), _rank_sum_above_zero, vectorized=True, n_resamples=9999,
                                       permutation_type="samples", alternative="two-sided").pvalue
            return float(statistic), float(p)
        res = stats.wilcoxon(d, zero_method=zero_method, alternative="two-sided")
        return float(res.statistic), float(res.pvalue)


def _rank_sum_above_zero(d: np.ndarray, axis: int = -1) -> np.ndarray:
    """``r_+``: the sum of the average ranks of ``|d|`` (zeros ranked too) where ``d > 0``, along ``axis``."""
    from scipy import stats

    return np.sum((d > 0) * stats.rankdata(np.abs(d), axis=axis), axis=axis)
