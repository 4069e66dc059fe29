"""Decision rules stated before the data: a target is a statement about a paired mean difference.

Every target of ``empc robustness``, ``empc compare`` and the transparent comparison is one of
two statements about ``Δ = mean(a_i − b_i)`` over pairs that met the same seed
(:class:`~.paired.PairedDifference`), each with a margin ``δ ≥ 0`` in Satisfaction units:

* **non-inferiority** — ``a`` is not worse than ``b`` by more than ``δ``: met when the lower bound
  of the 95 % interval of ``Δ`` lies above ``−δ``;
* **superiority** — ``a`` is better than ``b`` by more than ``δ``: met when the lower bound lies
  above ``+δ`` (``δ = 0``: better at all).

The interval alone decides. The rank test (the Wilcoxon signed-rank ``p``) is reported beside
the verdict, never instead of it: a target is about means, the test about ranks, and the two may
disagree near the edge. A margin given relative to a reference mean (``−1 %`` of open loop's
Satisfaction) is ``δ = share·mean(b)``, the reference being the comparison's own ``b``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from .paired import PairedDifference

__all__ = ["Rule", "Verdict", "decide", "tie", "classify", "CLASSES"]

Kind = Literal["non_inferiority", "superiority"]


@dataclass(frozen=True)
class Rule:
    """``kind`` with the margin ``share`` of the reference's mean (``relative=True``) or in
    Satisfaction units (``relative=False``)."""

    kind: Kind
    margin: float = 0.0
    relative: bool = True

    def __post_init__(self):
        if self.kind not in ("non_inferiority", "superiority"):
            raise ValueError(f"decision rule: kind must be non_inferiority or superiority, got {self.kind!r}")
        if not self.margin >= 0:
            raise ValueError(f"decision rule: the margin must be >= 0, got {self.margin!r}")

    def delta(self, d: PairedDifference) -> float:
        """The margin ``δ`` in Satisfaction units for this comparison."""
        return self.margin * abs(d.reference) if self.relative else self.margin

    def bound(self, d: PairedDifference) -> float:
        """The value the interval's lower bound must exceed: ``−δ`` or ``+δ``."""
        return -self.delta(d) if self.kind == "non_inferiority" else self.delta(d)

    def describe(self) -> str:
        """E.g. ``non-inferiority: the 95 % interval's lower bound above −1 % of the reference``."""
        sign = "−" if self.kind == "non_inferiority" else "+"
        size = (f"{self.margin:.3g}·reference" if self.relative and self.margin >= 1 else
                f"{self.margin:.2%} of the reference" if self.relative else f"{self.margin:g}")
        if self.margin == 0:
            size = "0"
            sign = ""
        return f"{self.kind.replace('_', '-')}: the 95 % interval's lower bound above {sign}{size}"


@dataclass(frozen=True)
class Verdict:
    """A rule applied to one paired difference: ``met``, the bound the interval had to clear,
    and the difference itself (with its rank-test ``p``, reported beside)."""

    rule: Rule
    difference: PairedDifference
    met: bool
    bound: float

    @property
    def half_width(self) -> float:
        """Half the interval's width: below the margin, the interval can decide either way."""
        return (self.difference.hi - self.difference.lo) / 2

    def text(self) -> str:
        """``Δ = +0.0012 [−0.0003, +0.0027], lower bound −0.0003 > −0.0095: met (non-inferiority ...); Wilcoxon p = 0.11``."""
        d = self.difference
        return (f"Δ = {d.mean:+.4f} [{d.lo:+.4f}, {d.hi:+.4f}], lower bound {d.lo:+.4f} "
                f"{'>' if self.met else '<='} {self.bound:+.4f}: {'met' if self.met else 'NOT met'} "
                f"(decided by {self.rule.describe()}); the rank test beside it: Wilcoxon p = {d.p:.2g}")


def decide(rule: Rule, d: PairedDifference) -> Verdict:
    """``rule`` applied to ``d``: met when ``d.lo > rule.bound(d)``."""
    b = rule.bound(d)
    return Verdict(rule, d, bool(d.lo > b), b)


def tie(d: PairedDifference) -> bool:
    """Whether the pairs are identical: every difference 0 (the same decisions, the same runs),
    a tie whatever the rule — not a win for either side."""
    return d.mean == 0.0 and d.lo == 0.0 and d.hi == 0.0


#: What :func:`classify` can say of ``a`` against ``b``.
CLASSES = ("better", "not worse", "tie", "worse", "undecided")


def classify(d: PairedDifference, margin: float) -> tuple[str, str]:
    """``a`` against ``b`` from ``d = a − b``: ``(class, the rule that decided it)``.

    ``tie`` when every pair is identical; ``better`` when the 95 % interval lies above 0
    (superiority, margin 0); ``worse`` when it lies below 0 (``b`` superior); ``not worse`` when
    it lies above ``−margin`` × ``b``'s mean (non-inferiority); else ``undecided`` (too wide for
    either). The interval alone decides."""
    if tie(d):
        return "tie", "every pair identical (the same decisions, the same runs)"
    sup = Rule("superiority", 0.0)
    if decide(sup, d).met:
        return "better", sup.describe()
    if d.hi < 0:
        return "worse", "superiority of the other: the 95 % interval's upper bound below 0"
    ni = Rule("non_inferiority", margin)
    if decide(ni, d).met:
        return "not worse", ni.describe()
    return "undecided", f"the 95 % interval reaches below −{margin:.2%} of the reference and above 0"
