"""What the robot saw for one decision, for the operator's monitor.

A :class:`Sight` is the camera frame an attempt looked at, the item's mask on it, the skill
estimator's passes on it, and where the question's crop sits on it. A domain offers it as its
attempt observation's ``sight`` attribute (the embodied feeding domain does with a camera);
the monitor (:mod:`empc_core.viz.sight`) draws the frame with the mask, the estimate and its
spread, and the person's drawn point mapped from the crop.

All pixel coordinates are the frame's (:mod:`.frames`: ``(u, v)`` [px], pixel (row i, column j)
covers ``[j, j+1) × [i, i+1)``). The crop's pixels map to the frame's by one scale and offset:
``(u, v) = origin + scale · (x, y)``.

With K passes of P points, ``x_kp``, the estimate is ``x̄_p = (1/K) Σ_k x_kp`` and its spread,
point by point, ``s_p = √((1/K) Σ_k ‖x_kp − x̄_p‖²)`` [frame px]: the mean of ``s_p²`` over the
points is the estimator's point variance (:func:`.estimation.estimate`) in frame px².
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .frames import Frame

__all__ = ["Sight"]


@dataclass(frozen=True, eq=False)
class Sight:
    """The frame a decision used, with what was found and estimated on it (module docstring).

    Attributes:
        frame: the camera frame.
        mask: (H, W) bool, the item's mask on the frame, or None.
        passes_px: (K, P, 2) the estimator's passes [frame px], or None.
        origin: ``(u0, v0)``, the question's crop's top-left corner on the frame [px].
        scale: frame px per crop px.
        crop_px: the crop's side [crop px] (0: no crop).
    """

    frame: Frame
    mask: np.ndarray | None = None
    passes_px: np.ndarray | None = None
    origin: tuple[float, float] = (0.0, 0.0)
    scale: float = 1.0
    crop_px: int = 0

    @property
    def estimate_px(self) -> np.ndarray | None:
        """(P, 2) the passes' mean [frame px], or None."""
        return None if self.passes_px is None else np.asarray(self.passes_px, dtype=float).mean(axis=0)

    @property
    def spread_px(self) -> np.ndarray | None:
        """(P,) each point's spread ``s_p`` over the passes [frame px], or None."""
        if self.passes_px is None:
            return None
        passes = np.asarray(self.passes_px, dtype=float)
        return np.sqrt(np.mean(np.sum((passes - passes.mean(axis=0)) ** 2, axis=-1), axis=0))

    @property
    def box(self) -> tuple[float, float, float, float] | None:
        """The crop's square on the frame, ``(u0, v0, u1, v1)`` [px], or None without a crop."""
        if not self.crop_px:
            return None
        side = self.scale * self.crop_px
        return (self.origin[0], self.origin[1], self.origin[0] + side, self.origin[1] + side)

    def to_frame(self, crop_pixels) -> np.ndarray:
        """Crop pixels (N, 2) as frame pixels (N, 2)."""
        p = np.asarray(crop_pixels, dtype=float).reshape(-1, 2)
        return p * self.scale + np.asarray(self.origin, dtype=float)
