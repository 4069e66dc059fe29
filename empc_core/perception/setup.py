"""What a domain is handed when a run config has a ``perception:`` section (``Domain.use_perception``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["PerceptionSetup"]


@dataclass(frozen=True)
class PerceptionSetup:
    """The run's perception.

    Attributes:
        camera: a :class:`~.frames.Camera`.
        segmenter: a :class:`~.segmenter.Segmenter`.
        skill_estimator: a :class:`~.estimation.SkillEstimator`.
        passes: estimator passes per estimate.
        max_frame_age_s: a frame older than this is never used [s].
        wait_s: how long to wait for a usable frame before holding the run [s].
        depth_search_px: how far from a drawn point its depth may be taken [px].
    """

    camera: Any
    segmenter: Any
    skill_estimator: Any
    passes: int = 16
    max_frame_age_s: float = 1.0
    wait_s: float = 2.0
    depth_search_px: float = 3.0
