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


#: ``np.power(step_decay, age)`` by (step_decay, age): the scalar update of eq. 1 takes its
#: decay from here, so it is the very number :func:`engagement_step` computes (numpy's power,
#: which may differ from Python's ``**`` in the last bit), at a dictionary look-up's cost.
_POWERS: dict[tuple[float, int], float] = {}


#: The impacts :meth:`OpenLoopEngagement.observe` updates by scalar arithmetic.
_SCALARS = (float, int, np.float64)


def _decay_power(step_decay: float, age: int) -> float:
    key = (step_decay, age)
    a = _POWERS.get(key)
    if a is None:
        if len(_POWERS) >= 4096:
            _POWERS.clear()
        a = _POWERS[key] = float(np.power(step_decay, age))
    return a


class OpenLoopEngagement:
    """The default engagement estimator: eq. 1 run open loop from ``g_0``.

    A better estimator (e.g. from gaze) is a drop-in: it provides ``state``, ``observe`` and
    ``value``."""

    def __init__(self, params: EngagementParams):
        self.params = params
        self.state = EngagementState(params.g0, 0)
        self._decay_of: EngagementParams | None = None
        self._decay = 0.0

    def _step_decay(self) -> float:
        """``self.params.step_decay``, computed once per ``params``."""
        if self._decay_of is not self.params:
            self._decay_of, self._decay = self.params, self.params.step_decay
        return self._decay

    def observe(self, t: int, impact: float | None) -> float:
        """Record that at step ``t`` a query of impact ``impact`` was asked (``None``: none);
        return ``g_t``."""
        if impact is None:
            return self.value(t)
        age = t - self.state.t_k
        if type(age) is int and type(impact) in _SCALARS:
            # engagement_step for one scalar query, the same floating-point operations (a numpy
            # float64, e.g. a simulated person's K(q) times their factor, as the float it holds)
            a = _decay_power(self._step_decay(), age)
            g = a * self.state.g_tk + (1.0 - a) * float(impact)
        else:
            g = float(engagement_step(self.state.g_tk, age, impact, True, self._step_decay()))
        self.state = EngagementState(g, t)
        return g

    def value(self, t: int) -> float:
        """``g_t`` as estimated now."""
        return self.state.at(t, self._step_decay())
