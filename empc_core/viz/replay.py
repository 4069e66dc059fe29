"""``empc replay LOG --ui``: a JSON Lines session log in the monitor, with a step slider.

A log may hold several sessions (``--log`` appends); each starts at a ``session_start``
event. The slider's position ``k`` shows the session as it stood at the end of step ``k``
(0: before the first step), the end of the run including its metrics.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

from ..errors import ConfigError
from ..events import SESSION_END, SESSION_START, STEP_END
from ..logged import NOT_JSON, log_bytes, log_rows
from ..operator_signals import operator_signals
from .explain import status_markdown
from .monitor import MonitorObserver, MonitorOptions

if TYPE_CHECKING:
    import viser

__all__ = ["read_sessions", "step_cuts", "ReplayMonitor", "serve_replay", "REPLAYED_FIELDS", "event_problem"]

_NUMBER, _WHOLE, _TEXT, _FLAG = "a number", "a whole number", "text", "true or false"

REPLAYED_FIELDS: dict[str, dict[str, str]] = {
    SESSION_START.name: {"domain": _TEXT, "policy": _TEXT, "T": _WHOLE, "g_des": _NUMBER, "tau_w": _NUMBER},
    "g_des_change": {"t": _WHOLE, "g_des": _NUMBER},
    "decision": {"t": _WHOLE, "attempt": _WHOLE, "g_des": _NUMBER, "tau_w": _NUMBER, "engagement_before": _NUMBER,
                 "workload_before": _NUMBER},
    "query": {"query": _TEXT},
    "attempt": {"t": _WHOLE, "attempt": _WHOLE, "skill": _TEXT, "success": _FLAG},
    STEP_END.name: {"t": _WHOLE, "engagement": _NUMBER, "g_des": _NUMBER, "workload": _NUMBER, "tau_w": _NUMBER},
    SESSION_END.name: {"metrics": "a mapping of metric names to numbers"},
}
"""The fields a replay reads from each kind of event (docs/cli.md lists every field), and what
each must be."""


def _is(value: Any, kind: str) -> bool:
    if kind == _NUMBER:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if kind == _WHOLE:
        return isinstance(value, int) and not isinstance(value, bool)
    if kind == _TEXT:
        return isinstance(value, str)
    if kind == _FLAG:
        return isinstance(value, bool)
    return isinstance(value, dict) and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                           for v in value.values())


def event_problem(event: dict[str, Any]) -> str | None:
    """Why ``event`` cannot be replayed (a field missing or of the wrong type), or None."""
    for name, kind in REPLAYED_FIELDS.get(event["event"], {}).items():
        if name not in event:
            return f"this {event['event']!r} event has no {name!r} ({kind}), which a replay reads"
        if not _is(event[name], kind):
            return f"this {event['event']!r} event's {name!r} must be {kind}, got {json.dumps(event[name])}"
    return None


def read_sessions(path: str | Path, warn: Callable[[str], None] | None = None,
                  check: bool = False) -> list[list[dict[str, Any]]]:
    """The sessions in the log at ``path``, each its list of events, in file order.

    A line that is not a JSON event (a line cut by a crash or a full disk) is skipped and
    ``warn`` (default: print to stderr) names it; so is a session without its
    ``session_end`` (the run did not finish). ``check``: every event must have the fields a
    replay reads (:data:`REPLAYED_FIELDS`); the first that does not raises
    :class:`ConfigError` naming the file, the line and the field."""
    warn = warn or (lambda text: print(f"warning: {text}", file=sys.stderr))
    p, raw = log_bytes(path, give="a JSON Lines log")
    sessions: list[list[dict[str, Any]]] = []
    for number, event in log_rows(raw):
        if isinstance(event, str):
            warn(f"{p}:{number}: {event}{' (cut by a crash?)' if event == NOT_JSON else ''}; skipped")
            continue
        problem = event_problem(event) if check else None
        if problem:
            raise ConfigError(f"{p}:{number}: {problem}; the line was changed, or not written by `empc run --log` "
                              "(docs/cli.md lists every event's fields)")
        if event["event"] == SESSION_START.name or not sessions:
            sessions.append([])
        sessions[-1].append(event)
    if not sessions:
        raise ConfigError(f"{p}: the log holds no session")
    for index, events in enumerate(sessions, 1):
        if events[-1]["event"] != SESSION_END.name:
            steps = [e.get("t") for e in events if e["event"] == STEP_END.name]
            warn(f"{p}: session {index} is incomplete: it stops after step {steps[-1] if steps else 0} "
                 "(no session_end; the run did not finish)")
    return sessions


def step_cuts(events: list[dict[str, Any]]) -> list[int]:
    """``cuts[k]``: how many of ``events`` make up the session at the end of step ``k``;
    ``cuts[0]`` covers what precedes the first decision and the last cut every event."""
    first = next((i for i, e in enumerate(events) if e["event"] == "decision"), len(events))
    ends = [i + 1 for i, e in enumerate(events) if e["event"] == STEP_END.name]
    if ends:
        ends[-1] = len(events)
    return [first, *ends]


class ReplayMonitor(MonitorObserver):
    """The monitor showing a logged session; a step slider replaces pause and speed."""

    def __init__(self, events: list[dict[str, Any]], options: MonitorOptions | None = None):
        super().__init__(options)
        self.events = events
        self.cuts = step_cuts(events)
        from ..plugins import load_robot  # a replay is a command, above the registry

        self.robot_loader = load_robot
        start = next((e for e in events if e.get("event") == SESSION_START.name), {})
        if self._robot_name is None and start.get("robot"):  # the log names the robot that ran
            self._robot_name = str(start["robot"])
            self._robot_home = start.get("robot_home")

    def _status_text(self) -> str:
        return status_markdown(self.state, "replay")

    def _build_controls(self, gui: "viser.GuiApi") -> None:
        """The step slider (and the whole run shown at start)."""
        steps = len(self.cuts) - 1
        slider = gui.add_slider("Replay up to step", 0, max(steps, 1), 1, steps, disabled=steps == 0)

        @slider.on_update
        def _(_event) -> None:
            self.show(self.events[: self.cuts[int(slider.value)]])

    def start(self, host: str | None = None, port: int | None = None) -> str:
        """Serve the replay, showing the whole session."""
        url = super().start(host, port)
        self.show(self.events)
        return url


def serve_replay(events: list[dict[str, Any]], host: str = "127.0.0.1", port: int = 8080, out: Any = None) -> None:
    """Serve ``events`` in a :class:`ReplayMonitor`, print its address, and serve until Ctrl-C
    or SIGTERM (heard even when the process inherited SIGINT ignored, as a script's background
    job does: :func:`~empc_core.operator_signals.operator_signals`)."""
    out = out or sys.stdout
    monitor = ReplayMonitor(events, MonitorOptions(host=host, port=port))
    try:
        with operator_signals():
            print(f"replay: {monitor.start()}", file=out, flush=True)
            while True:
                time.sleep(0.5)
    except KeyboardInterrupt:
        pass
    finally:
        monitor.close()
