"""Engagement dynamics (paper eq. 1, read as in ``paper-notes`` §2).

At a step ``t`` with a query ``q_t`` of impact ``K(q_t)``::

    g_t = a·g_{t_k} + (1 − a)·K(q_t),   a = exp(−λ_g δ_t),   t_k ← t

and at a step without a query ``g_t = a·g_{t_k}``, where ``δ_t = seconds_per_step·(t − t_k)``
[s] and ``g_{t_k}`` is the engagement at the most recent query (the task start before any).
A second query within the same step has ``δ = 0`` and so adds no engagement.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError

__all__ = ["EngagementParams", "EngagementState", "engagement_step", "OpenLoopEngagement"]


@dataclass(frozen=True)
class EngagementParams:
    """Parameters of eq. 1: ``λ_g`` [1/s], ``seconds_per_step`` [s], initial engagement ``g_0``."""

    lambda_g: float
    seconds_per_step: float
    g0: float

    def __post_init__(self) -> None:
        if not self.lambda_g > 0:
            raise ConfigError(f"engagement.lambda_g must be > 0 [1/s], got {self.lambda_g}")
        if not self.seconds_per_step > 0:
            raise ConfigError(f"engagement.seconds_per_step must be > 0 [s], got {self.seconds_per_step}")
        if not 0.0 <= self.g0 <= 1.0:
            raise ConfigError(f"engagement.g0 must lie in [0, 1], got {self.g0}")

    @property
    def step_decay(self) -> float:
        """``exp(−λ_g·seconds_per_step)``: the memory kept over one step."""
        return float(np.exp(-self.lambda_g * self.seconds_per_step))


def engagement_step(g_tk, age, impact, queried, step_decay):
    """Vectorised eq. 1.

    Args:
        g_tk: engagement at the last query, any shape.
        age: ``t − t_k`` in steps (≥ 0), broadcastable.
        impact: ``K(q_t)`` of the query asked (ignored where ``queried`` is false).
        queried: whether a query is asked at ``t``.
        step_decay: ``exp(−λ_g·seconds_per_step)``.

    Returns:
        ``g_t``, broadcast shape.
    """
    a = np.power(step_decay, age)
    decayed = a * g_tk
    return np.where(queried, decayed + (1.0 - a) * impact, decayed)


@dataclass(frozen=True)
class EngagementState:
    """What the controller needs of engagement: ``g_{t_k}`` and the step ``t_k`` of the last
    query (0 = task start)."""

    g_tk: float
    t_k: int

    def at(self, t: int, step_decay: float) -> float:
        """``g_t`` at step ``t`` if nothing is asked until then."""
        return float(self.g_tk * step_decay ** (t - self.t_k))


class OpenLoopEngagement:
    """The default engagement estimator: eq. 1 run open loop from ``g_0``.

    A better estimator (e.g. from gaze) is a drop-in: it provides ``state``, ``observe`` and
    ``value``."""

    def __init__(self, params: EngagementParams):
        self.params = params
        self.state = EngagementState(params.g0, 0)

    def observe(self, t: int, impact: float | None) -> float:
        """Record that at step ``t`` a query of impact ``impact`` was asked (``None``: none);
        return ``g_t``."""
        if impact is None:
            return self.value(t)
        g = float(engagement_step(self.state.g_tk, t - self.state.t_k, impact, True, self.params.step_decay))
        self.state = EngagementState(g, t)
        return g

    def value(self, t: int) -> float:
        """``g_t`` as estimated now."""
        return self.state.at(t, self.params.step_decay)
