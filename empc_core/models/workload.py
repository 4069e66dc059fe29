"""Linear workload model (paper eq. 3, ``paper-notes`` §3)::

    w_t = γ·w_init + Σ_{j=0}^{H−1} w_jᵀ q_{t−j} + w_0

with per-lag weights ``w_j`` (shape (H, 2)) and the action ``q_{t−j} = [q_d, q_rd]`` summed
over the queries asked in step ``t − j``. ``w_t`` is clipped to [0, 1] when reported, not
inside the controller's cost.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError

__all__ = ["WorkloadModel", "WorkloadTracker"]


@dataclass(frozen=True, eq=False)
class WorkloadModel:
    """``kernel``: the per-lag weights ``w_j``, shape (H, 2), lag 0 first; ``bias``:
    ``γ·w_init + w_0``."""

    kernel: np.ndarray
    bias: float = 0.0

    def __post_init__(self) -> None:
        k = np.asarray(self.kernel, dtype=float)
        if k.ndim != 2 or k.shape[1] != 2 or k.shape[0] < 1:
            raise ConfigError(f"workload.weights must have shape (H, 2) with H ≥ 1, got {k.shape}")
        if np.any(k < 0):
            raise ConfigError("workload.weights must be ≥ 0 (a query never lowers workload)")
        k.setflags(write=False)
        object.__setattr__(self, "kernel", k)
        # what a run's tracker and E-MPC's solution cache read of the (read-only) kernel
        object.__setattr__(self, "_weights", tuple(tuple(map(float, row)) for row in k))
        object.__setattr__(self, "_kernel_bytes", k.tobytes())

    @property
    def horizon(self) -> int:
        """``H``: how many steps of interaction history count."""
        return self.kernel.shape[0]

    @property
    def is_constant(self) -> bool:
        """True when every lag has the same weight (the default kernel)."""
        return bool(np.all(self.kernel == self.kernel[0]))

    def workload(self, history: np.ndarray) -> np.ndarray:
        """``w_t`` (unclipped) from ``history`` of shape (..., H', 2), newest first
        (``history[..., 0, :] = q_t``); lags beyond ``H`` are ignored, missing lags are 0."""
        h = np.asarray(history, dtype=float)
        n = min(h.shape[-2], self.horizon)
        return self.bias + np.einsum("...jk,jk->...", h[..., :n, :], self.kernel[:n])


#: Read-only history arrays by (horizon, per-step sums): runs meet the same histories again.
_HISTORIES: dict[tuple, np.ndarray] = {}


class WorkloadTracker:
    """The interaction history of one run: per-step summed actions, newest first."""

    def __init__(self, model: WorkloadModel):
        self.model = model
        self._steps: deque[tuple[float, float]] = deque([(0.0, 0.0)], maxlen=model.horizon)
        weights = getattr(model, "_weights", None)
        self._weights = weights if weights is not None else [tuple(map(float, row)) for row in model.kernel]
        self._history: np.ndarray | None = None

    def add(self, q) -> None:
        """A query ``q = [q_d, q_rd]`` was asked in the current step."""
        d, rd = self._steps[0]
        self._steps[0] = (d + float(q[0]), rd + float(q[1]))
        self._history = None

    def advance(self) -> None:
        """Start the next step."""
        self._steps.appendleft((0.0, 0.0))
        self._history = None

    def history(self) -> np.ndarray:
        """Shape (H, 2), newest (current step) first, zero-padded; read-only (and so shared by
        trackers of the process with the same history and horizon)."""
        if self._history is None:
            steps = tuple(self._steps)
            key = (self.model.horizon, steps)
            out = _HISTORIES.get(key)
            if out is None:
                out = np.zeros((self.model.horizon, 2))
                out[: len(steps)] = steps
                out.setflags(write=False)
                if len(_HISTORIES) >= 1 << 15:
                    _HISTORIES.clear()
                _HISTORIES[key] = out
            self._history = out
        return self._history

    def current(self) -> float:
        """``w_t`` of the current step so far (unclipped)."""
        return self.model.bias + sum([w[0] * q[0] + w[1] * q[1] for w, q in zip(self._weights, self._steps)])
