"""``empc export LOG --to OUT``: a session log as an MCAP file (Foxglove) or a rosbag2 folder.

Each output is written beside its final place and renamed into it once complete, so an output
is whole or absent; a log with nothing in it writes nothing.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable

from ..errors import ConfigError
from ..logged import LoggedSession, read_log
from .recording import Recording

__all__ = ["FORMATS", "export_log", "output_paths"]

FORMATS = ("mcap", "rosbag2")


def output_paths(out: Path, indices: list[int], split: bool) -> list[Path]:
    """Where the sessions ``indices`` go: ``out`` itself, or one path per session
    (``run.mcap`` → ``run-1.mcap``, ``run-2.mcap``; a folder ``bag`` → ``bag-1``, ``bag-2``)."""
    if not split:
        return [out]
    return [out.with_name(f"{out.stem}-{i}{out.suffix}") for i in indices]


def _check_target(path: Path, fmt: str, force: bool) -> None:
    if not path.exists():
        folder = next(p for p in path.resolve().parents if p.exists())
        if not folder.is_dir():
            raise ConfigError(f"--to {path}: cannot be written ({folder} is a file, not a folder); give another --to")
        return
    if not force:
        raise ConfigError(f"{path}: exists; give --force to replace it, or another --to")
    if fmt == "mcap" and path.is_dir():
        raise ConfigError(f"{path}: is a directory; an MCAP export is one file")
    if fmt == "rosbag2" and (not path.is_dir() or not (path / "metadata.yaml").is_file()):
        raise ConfigError(f"{path}: exists and is not a rosbag2 folder (no metadata.yaml); --force replaces only "
                          "a rosbag2 folder: remove it yourself or give another --to")


def _write(sessions: list[LoggedSession], target: Path, fmt: str, log: Path,
           robot_loader: Callable[[str], Any] | None, warn: Callable[[str], None]) -> int:
    """Write ``sessions`` to ``target`` through a temporary path beside it; the number of messages."""
    target.parent.mkdir(parents=True, exist_ok=True)
    if fmt == "mcap":
        from .mcap_out import McapSink

        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", dir=target.parent)
        try:
            with os.fdopen(fd, "wb") as fh:
                recording = Recording(McapSink(fh), str(log), robot_loader, warn)
                _feed(recording, sessions, log)
                recording.finish()
                fh.flush()
                os.fsync(fh.fileno())
            os.chmod(tmp, 0o644)
            os.replace(tmp, target)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return recording.messages
    from .rosbag2_out import Rosbag2Sink

    holder = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    try:
        folder = holder / target.name
        recording = Recording(Rosbag2Sink(folder), str(log), robot_loader, warn)
        _feed(recording, sessions, log)
        recording.finish()
        if target.exists():  # checked by _check_target: a rosbag2 folder the user asked to replace
            shutil.rmtree(target)
        os.replace(folder, target)
    finally:
        shutil.rmtree(holder, ignore_errors=True)
    return recording.messages


def _feed(recording: Recording, sessions: list[LoggedSession], log: Path) -> None:
    """Every event of ``sessions`` to ``recording``; an event whose fields the export cannot read
    (a missing one, text where a number belongs) is a :class:`ConfigError` naming the log's line
    (the output, written through a temporary path, is then not written)."""
    for session in sessions:
        recording.begin(session.index)
        for number, event in zip(session.lines, session.events):
            try:
                recording.feed(event)
            except (KeyError, TypeError, ValueError) as exc:
                what = f"it has no {exc.args[0]!r}" if isinstance(exc, KeyError) else str(exc)
                raise ConfigError(f"{log}:{number}: this {event.get('event')!r} event cannot be exported ({what}); "
                                  "the line was changed, or not written by `empc run --log` (docs/cli.md lists "
                                  "every event's fields); no file written") from None


def export_log(log: str | Path, out: str | Path, fmt: str = "mcap", split: bool = False, session: int | None = None,
               force: bool = False, warn: Callable[[str], None] | None = None,
               robot_loader: Callable[[str], Any] | None = None) -> list[tuple[Path, int]]:
    """Export the log at ``log`` to ``out`` as ``fmt`` (``mcap`` or ``rosbag2``): every session
    in one output (each message names its session), one output per session with ``split``, or
    only session ``session`` (from 1). Returns each output written with its message count.

    Raises :class:`~empc_core.errors.ConfigError` for a log with no event, an unknown format or
    session, or an output that exists (unless ``force``)."""
    warn = warn or (lambda text: print(f"warning: {text}", file=sys.stderr))
    if fmt not in FORMATS:
        raise ConfigError(f"--format {fmt}: not a format; give one of {', '.join(FORMATS)}")
    log, out = Path(log), Path(out)
    if out.resolve() == log.resolve():
        raise ConfigError(f"--to {out}: is the log itself; give another path")
    sessions = read_log(log, warn)
    if session is not None:
        if not 1 <= session <= len(sessions):
            raise ConfigError(f"{log}: --session {session}: the log holds sessions 1 to {len(sessions)}")
        sessions = [sessions[session - 1]]
    targets = output_paths(out, [s.index for s in sessions], split)
    for target in targets:
        _check_target(target, fmt, force)
    groups = [[s] for s in sessions] if split else [sessions]
    return [(target, _write(group, target, fmt, log, robot_loader, warn)) for target, group in zip(targets, groups)]
