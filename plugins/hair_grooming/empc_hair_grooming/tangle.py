"""Tangle dynamics of the hair sections.

Each section has a tangle level ``τ ∈ [0, 1]`` (0 smooth, 1 matted), drawn per run uniformly in
``initial``. Spraying a section marks it sprayed until it has been combed. A comb stroke of
quality ``s`` (``stroke.py``) that the arm carries out

* snags with probability ``p_snag = snag_scale · τ_e · (1 − stroke_relief · s)``, where the
  effective tangle ``τ_e = τ · spray_factor`` when sprayed and ``τ`` otherwise;
* reduces the tangle to ``τ · (1 − r · s)``, ``r = comb_reduction`` (``sprayed_reduction`` when
  sprayed), and by half as much when it snagged.

A smoothing pass snags with probability ``smooth_snag_scale · τ`` and, when it does not, reduces
``τ`` by the factor ``1 − smooth_reduction``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

__all__ = ["TangleOptions", "TangleState"]


class TangleOptions(BaseModel):
    """Tangle dynamics; defaults in ``defaults.yaml`` (``tangle``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    initial: tuple[float, float] = Field(description="range of the initial tangle level, in [0, 1]")
    spray_threshold: float = Field(ge=0, le=1, description="initial tangle from which the plan sprays first")
    spray_factor: float = Field(gt=0, le=1, description="effective tangle factor once sprayed")
    snag_scale: float = Field(ge=0, description="P(snag) per unit effective tangle")
    stroke_relief: float = Field(ge=0, le=1, description="how much a good stroke lowers the snag risk")
    comb_reduction: float = Field(ge=0, le=1, description="tangle reduction of a perfect stroke, unsprayed")
    sprayed_reduction: float = Field(ge=0, le=1, description="tangle reduction of a perfect stroke, sprayed")
    smooth_snag_scale: float = Field(ge=0, description="P(a smoothing pass snags) per unit tangle")
    smooth_reduction: float = Field(ge=0, le=1, description="tangle reduction of a smoothing pass")
    clog_probability: float = Field(ge=0, le=1, description="P(the spray nozzle fails)")


@dataclass
class TangleState:
    """Tangle level and sprayed flag per section, for one run."""

    options: TangleOptions
    level: dict[str, float] = field(default_factory=dict)
    sprayed: dict[str, bool] = field(default_factory=dict)

    @classmethod
    def draw(cls, options: TangleOptions, sections, rng: np.random.Generator) -> "TangleState":
        lo, hi = options.initial
        return cls(options, {s: float(rng.uniform(lo, hi)) for s in sections}, {s: False for s in sections})

    def effective(self, section: str) -> float:
        """``τ_e`` of ``section``."""
        factor = self.options.spray_factor if self.sprayed[section] else 1.0
        return self.level[section] * factor

    def snag_probability(self, section: str, quality: float) -> float:
        """``p_snag`` of a stroke of quality ``quality`` ∈ [0, 1] on ``section``."""
        o = self.options
        return float(np.clip(o.snag_scale * self.effective(section) * (1.0 - o.stroke_relief * quality), 0.0, 1.0))

    def comb(self, section: str, quality: float, snagged: bool) -> float:
        """Apply a carried-out stroke; returns the new tangle level."""
        o = self.options
        r = o.sprayed_reduction if self.sprayed[section] else o.comb_reduction
        r *= quality * (0.5 if snagged else 1.0)
        self.level[section] = float(self.level[section] * (1.0 - r))
        self.sprayed[section] = False
        return self.level[section]

    def spray(self, section: str) -> None:
        self.sprayed[section] = True

    def smooth_snag_probability(self, section: str) -> float:
        return float(np.clip(self.options.smooth_snag_scale * self.level[section], 0.0, 1.0))

    def smooth(self, section: str) -> float:
        """Apply a smoothing pass that did not snag; returns the new tangle level."""
        self.level[section] = float(self.level[section] * (1.0 - self.options.smooth_reduction))
        return self.level[section]
