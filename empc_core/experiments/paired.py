"""Paired comparisons of two methods run on the same seeds (common random numbers).

When two methods meet the same seeds (the same true ``g_0``, skill outcomes and confidences),
rollout ``i`` of one and rollout ``i`` of the other form a pair, and what varies from seed to
seed cancels in their difference ``d_i = a_i − b_i``. An unpaired test (Mann-Whitney U) ignores
that and answers a different question (are the two samples alike?), with less power for a shift.

* **The test**: the two-sided Wilcoxon signed-rank test of the differences (``scipy.stats.wilcoxon``)
  rather than the paired t-test, because the differences are far from normal: many are exactly
  0 (both methods took the same decisions, the same run) and a few are large (a run that paid
  for a step over ``τ_w``, or a lapse after lapse), and the t-test's p would be driven by those
  few. Zero differences are ranked with the others and then left out of the sum (Pratt's rule,
  ``zero_method="pratt"``): a pair that came out the same is evidence of no difference and keeps
  its place in the ranks, where scipy's default (dropping the zeros before ranking) would rank
  the pairs that differ among themselves only, as if the identical runs had not been run.
* **The interval**: the mean difference with its 95 % bias-corrected and accelerated bootstrap
  interval (``scipy.stats.bootstrap``, 9999 resamples of the pairs, a fixed seed so that a
  report is the same every time); the percentile interval where BCa is undefined (too few
  distinct differences), the point itself when every difference is the same. The targets are
  stated on means, hence an interval of the mean; the test is of location by ranks, so the
  two may disagree near the edge (an interval that excludes 0 with p just over 0.05, or the
  reverse), which a report then shows as it is.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..signed_rank import signed_rank_test

__all__ = ["PairedDifference", "paired_difference", "flipped"]

_RESAMPLES = 9999
_BOOTSTRAP_SEED = 20240519


@dataclass(frozen=True)
class PairedDifference:
    """``a − b`` over ``n`` pairs: the mean difference, its interval [``lo``, ``hi``] at
    ``confidence``, the mean of ``b`` (``reference``, for a relative difference) and the
    two-sided Wilcoxon signed-rank ``p`` (1.0 when every difference is 0)."""

    n: int
    mean: float
    lo: float
    hi: float
    reference: float
    p: float
    confidence: float = 0.95

    @property
    def relative(self) -> float:
        """``mean / reference``: the difference as a share of ``b``'s mean (NaN if that is 0)."""
        return self.mean / self.reference if self.reference else float("nan")

    def below(self, alpha: float) -> bool:
        """Whether ``a`` is significantly below ``b``: a negative mean difference with ``p < alpha``."""
        return self.mean < 0 and self.p < alpha

    def above(self, alpha: float) -> bool:
        """Whether ``a`` is significantly above ``b``: a positive mean difference with ``p < alpha``."""
        return self.mean > 0 and self.p < alpha


def flipped(d: PairedDifference) -> PairedDifference:
    """``b − a`` from ``a − b``: the mean and the interval negated (the same resamples), the
    reference ``a``'s mean, the same two-sided ``p``."""
    return PairedDifference(d.n, -d.mean, -d.hi, -d.lo, d.reference + d.mean, d.p, d.confidence)


def paired_difference(a, b, confidence: float = 0.95) -> PairedDifference:
    """:class:`PairedDifference` of ``a − b``; ``a[i]`` and ``b[i]`` must come from the same seed.

    Raises:
        ValueError: the two do not have the same length, or there are no pairs.
    """
    from scipy import stats

    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"paired samples must be 1-D and of the same length, got {a.shape} and {b.shape}")
    if a.size == 0:
        raise ValueError("no pairs to compare")
    d = a - b
    mean = float(d.mean())
    if np.all(d == d[0]):
        return PairedDifference(int(d.size), mean, mean, mean, float(b.mean()), 1.0 if d[0] == 0 else
                                signed_rank_test(d)[1], confidence)
    lo, hi = _interval(d, confidence, stats)
    return PairedDifference(int(d.size), mean, lo, hi, float(b.mean()), signed_rank_test(d)[1], confidence)


def _interval(d: np.ndarray, confidence: float, stats) -> tuple[float, float]:
    for method in ("BCa", "percentile"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a degenerate BCa says so by a warning and NaN bounds
            ci = stats.bootstrap((d,), np.mean, confidence_level=confidence, n_resamples=_RESAMPLES, method=method,
                                 random_state=np.random.default_rng(_BOOTSTRAP_SEED)).confidence_interval
        if np.isfinite(ci.low) and np.isfinite(ci.high):
            return float(ci.low), float(ci.high)
    return float(d.mean()), float(d.mean())
