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
from .explain import status_markdown
from .monitor import MonitorObserver, MonitorOptions

if TYPE_CHECKING:
    import viser

__all__ = ["read_sessions", "step_cuts", "ReplayMonitor", "serve_replay"]


def read_sessions(path: str | Path, warn: Callable[[str], None] | None = None) -> list[list[dict[str, Any]]]:
    """The sessions in the log at ``path``, each its list of events, in file order.

    A line that is not a JSON event (a line cut by a crash or a full disk) is skipped and
    ``warn`` (default: print to stderr) names it; so is a session without its
    ``session_end`` (the run did not finish)."""
    warn = warn or (lambda text: print(f"warning: {text}", file=sys.stderr))
    p = Path(path)
    try:
        raw = p.read_bytes()
    except IsADirectoryError:
        raise ConfigError(f"{p}: is a directory; give a JSON Lines log") from None
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read: {exc.strerror}") from None
    sessions: list[list[dict[str, Any]]] = []
    for number, line in enumerate(raw.split(b"\n"), 1):
        if not line.strip():
            continue
        try:
            event = json.loads(line.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError):
            warn(f"{p}:{number}: not a complete JSON event (cut by a crash?); skipped")
            continue
        if not isinstance(event, dict) or "event" not in event:
            warn(f"{p}:{number}: not an event (a JSON object with an \"event\" key); skipped")
            continue
        if event["event"] == "session_start" or not sessions:
            sessions.append([])
        sessions[-1].append(event)
    if not sessions:
        raise ConfigError(f"{p}: the log holds no session")
    for index, events in enumerate(sessions, 1):
        if events[-1]["event"] != "session_end":
            steps = [e["t"] for e in events if e["event"] == "step_end"]
            warn(f"{p}: session {index} is incomplete: it stops after step {steps[-1] if steps else 0} "
                 "(no session_end; the run did not finish)")
    return sessions


def step_cuts(events: list[dict[str, Any]]) -> list[int]:
    """``cuts[k]``: how many of ``events`` make up the session at the end of step ``k``;
    ``cuts[0]`` covers what precedes the first decision and the last cut every event."""
    first = next((i for i, e in enumerate(events) if e["event"] == "decision"), len(events))
    ends = [i + 1 for i, e in enumerate(events) if e["event"] == "step_end"]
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
        start = next((e for e in events if e.get("event") == "session_start"), {})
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
    """Serve ``events`` in a :class:`ReplayMonitor`, print its address, and serve until Ctrl-C."""
    out = out or sys.stdout
    monitor = ReplayMonitor(events, MonitorOptions(host=host, port=port))
    print(f"replay: {monitor.start()}", file=out, flush=True)
    try:
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        pass
    finally:
        monitor.close()
