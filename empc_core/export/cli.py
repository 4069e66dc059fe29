"""The command line of exports: ``empc export`` and ``empc run``'s ``--mcap`` and ``--pictures``."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..errors import ConfigError

__all__ = ["add_export_parser", "add_recording_options", "check_recording_options", "attach_recording"]


def _cmd_export(args: argparse.Namespace) -> int:
    from .export import export_log

    written = export_log(args.log, args.to, fmt=args.format, split=args.split, session=args.session,
                         force=args.force)
    for path, messages in written:
        print(f"wrote {path} ({messages} messages)")
    return 0


def add_export_parser(sub: Any, positive: Any) -> None:
    """``empc export LOG --to OUT [--format mcap|rosbag2] [--split | --session N] [--force]``."""
    p = sub.add_parser("export", help="a session log as MCAP (Foxglove) or a rosbag2 folder (docs/cli.md)")
    p.add_argument("log", type=Path, help="JSON Lines session log (empc run --log)")
    p.add_argument("--to", type=Path, required=True, help="the MCAP file, or the rosbag2 folder, to write")
    p.add_argument("--format", choices=("mcap", "rosbag2"), default="mcap",
                   help="mcap (default: JSON channels with JSON Schemas, for Foxglove) or rosbag2 (a folder with "
                        "MCAP storage and ROS 2's standard types; the rosbag2 extra)")
    which = p.add_mutually_exclusive_group()
    which.add_argument("--split", action="store_true",
                       help="one output per session (OUT-1.mcap, OUT-2.mcap, ...) instead of one with every session")
    which.add_argument("--session", type=positive, default=None, help="only this session of the log, from 1")
    p.add_argument("--force", action="store_true", help="replace an output that exists")
    p.set_defaults(func=_cmd_export)


def add_recording_options(p: argparse.ArgumentParser) -> None:
    """``empc run``'s ``--mcap FILE`` and ``--pictures``."""
    p.add_argument("--mcap", type=Path, default=None, metavar="FILE",
                   help="also record the session as MCAP while it runs (with --log; flushed every step; after a "
                        "kill, empc export rebuilds it from the log)")
    p.add_argument("--pictures", action="store_true",
                   help="log each question's pictures (PNG, picture events) so that exports show them (with --log)")


def check_recording_options(args: argparse.Namespace) -> None:
    """Refuse ``--mcap`` or ``--pictures`` without ``--log`` before anything runs."""
    for flag, value in (("--mcap", args.mcap), ("--pictures", args.pictures)):
        if value and not args.log:
            raise ConfigError(f"{flag} needs --log PATH: the JSON Lines log is the session's crash-safe record, "
                              "and what an MCAP recording or the pictures are written from")
    if args.mcap is not None and args.log is not None and Path(args.mcap).resolve() == Path(args.log).resolve():
        raise ConfigError(f"--mcap {args.mcap}: is the log itself; give another file")
    if args.mcap is not None and Path(args.mcap).exists():
        raise ConfigError(f"--mcap {args.mcap}: exists; remove it or give another file (empc export rebuilds any "
                          "recording from its log)")
    if args.mcap is not None:
        try:
            import mcap  # noqa: F401
        except ImportError:
            raise ConfigError("--mcap needs the mcap library: pip install 'empc[export]'") from None


def attach_recording(args: argparse.Namespace, session: Any) -> None:
    """Add the observers ``--pictures`` and ``--mcap`` ask for to ``session``, after its log of
    ``--log`` (a :class:`~empc_core.observers.JsonlLog` among its observers)."""
    if not (args.pictures or args.mcap is not None):
        return
    from ..observers import JsonlLog

    log = next(o for o in session.observers if isinstance(o, JsonlLog) and Path(o.path) == Path(args.log))
    if args.pictures:
        from .pictures import PictureLog

        pictures = PictureLog(log)
        session.observers.append(pictures)
    if args.mcap is not None:
        from .live import LiveRecorder

        session.observers.append(LiveRecorder(args.mcap, log))
