"""Live browser views of a session, served with viser (the optional ``ui`` extra).

* :mod:`.monitor` — the operator's monitor, an observer: step, attempt, skill, confidence,
  live curves of ``g_t``, ``g_des``, ``w_t``, ``τ_w``, the last decision explained, pause and
  run speed, and the robot arm when the domain has one.
* The participant's tablet is a web page of its own, :mod:`empc_core.tablet` (Starlette).
* :mod:`.app` — ``empc run CONFIG --ui``: both servers around a session run in a worker thread.
* :mod:`.replay` — ``empc replay LOG --ui``: a JSON Lines log in the monitor, with a step slider.

viser is imported only when a server starts, so the core works without the extra.
"""

from .monitor import MonitorObserver, MonitorOptions
from ..tablet import TabletOptions, TabletResponder

__all__ = ["MonitorObserver", "MonitorOptions", "TabletOptions", "TabletResponder"]
