"""The monitor's time series: ``g_t``, ``g_des``, ``w_t``, ``τ_w`` and the queries asked.

The x axis is the task step. Step ``t`` spans ``[t, t + 1)``: its decisions are sampled at
``t + (1 − 2^−r) / 2`` for attempt ``r`` (``t``, ``t + 0.25``, ``t + 0.375``, …, always before
``t + 0.5``), and its end-of-step record at ``t + 0.9`` (never at ``t + 1``, where the next
step's first decision is: the chart draws a marker only on the first of equal x values, so the
newest query's marker would wait for the next sample). A decision sample holds the engagement
and workload the policy saw; the end-of-step sample holds the recorded ``g_t`` and ``w_t``.
Workload is shown clipped to [0, 1], as it is recorded. Each query type has a marker series,
``NaN`` except where a query of that type was asked, placed on the engagement curve.
"""

from __future__ import annotations

import bisect
import math
from typing import Any

import numpy as np
from ..events import DECISION, QUERY, SESSION_START, STEP_END

__all__ = ["decision_x", "STEP_END_X", "CurveBuffer"]

STEP_END_X = 0.9
"""Where in step ``t``'s span ``[t, t + 1)`` its end-of-step record is drawn."""


def decision_x(t: int, attempt: int) -> float:
    """The x position [steps] of the decision before attempt ``attempt`` of step ``t``."""
    return t + 0.5 * (1.0 - 2.0 ** (-attempt))


class CurveBuffer:
    """Accumulates samples from session events; :meth:`arrays` gives them to a chart."""

    LINES = ("g_t", "g_des", "w_t", "tau_w")

    def __init__(self) -> None:
        self.query_names: list[str] = []
        self.clear()

    def clear(self, query_names: list[str] | None = None) -> None:
        """Forget every sample; ``query_names`` (when given) sets the marker series."""
        if query_names is not None:
            self.query_names = list(query_names)
        self._x: list[float] = []
        self._lines: dict[str, list[float]] = {name: [] for name in self.LINES}
        self._markers: dict[str, list[float]] = {name: [] for name in self.query_names}

    def __len__(self) -> int:
        return len(self._x)

    def apply(self, event: dict[str, Any]) -> bool:
        """Add what ``event`` contributes; True when a sample or marker was added."""
        kind = event.get("event")
        if kind == SESSION_START.name:
            self.clear(list(event.get("queries", [])))
            return True
        if kind == DECISION.name:
            self._append(decision_x(event["t"], event["attempt"]), event["engagement_before"],
                         event["g_des"], event["workload_before"], event["tau_w"])
            return True
        if kind == QUERY.name and self._x:
            name = event["query"]
            if name not in self._markers:
                self.query_names.append(name)
                self._markers[name] = [math.nan] * len(self._x)
            self._markers[name][-1] = self._lines["g_t"][-1]
            return True
        if kind == STEP_END.name:
            self._append(event["t"] + STEP_END_X, event["engagement"], event["g_des"], event["workload"], event["tau_w"])
            return True
        return False

    def _append(self, x: float, g: float, g_des: float, w: float, tau_w: float) -> None:
        self._x.append(float(x))
        for name, value in zip(self.LINES, (g, g_des, min(1.0, max(0.0, w)), tau_w)):
            self._lines[name].append(float(value))
        for values in self._markers.values():
            values.append(math.nan)

    def arrays(self, window: float | None = None) -> tuple[np.ndarray, ...]:
        """``(x, g_t, g_des, w_t, τ_w, marker per query type…)``, float64 arrays of one length;
        only the last ``window`` steps when given."""
        start = 0 if window is None or not self._x else bisect.bisect_left(self._x, self._x[-1] - window)
        columns = [self._x, *(self._lines[n] for n in self.LINES), *(self._markers[n] for n in self.query_names)]
        return tuple(np.asarray(c[start:], dtype=np.float64) for c in columns)
