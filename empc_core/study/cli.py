"""``empc study run | analyze | gaze | attach-video | power`` (docs/study.md)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from ..errors import ConfigError

__all__ = ["add_study_parser"]


def add_study_parser(sub: Any, positive: Any, port: Any, number: Any) -> None:
    """The ``study`` command's parser, with the ``empc`` command's argument types (``number(low,
    high, ...)``: a number refused outside its interval, naming what is allowed)."""
    fraction, seconds = number(0, 1), number(0, 86400, what="seconds")
    p = sub.add_parser("study", help="a user study: run participants, analyze, power (docs/study.md)")
    study_sub = p.add_subparsers(dest="study_command", required=True)

    r = study_sub.add_parser("run", help="one participant's whole session on the tablet, or N simulated ones")
    r.add_argument("study", type=Path, help="study file, e.g. configs/study_paper.yaml")
    r.add_argument("--out", type=Path, required=True, help="study folder (one sub-folder per participant)")
    who = r.add_mutually_exclusive_group(required=True)
    who.add_argument("--participant", help="pseudonymous ID, e.g. P07 (run again to resume)")
    who.add_argument("--simulated", type=positive, help="run N simulated participants headless")
    r.add_argument("--ui", action="store_true", help="serve the operator's monitor too (the tablet is always served)")
    r.add_argument("--host", default=None, help="address the tablet binds (default 127.0.0.1; docs/ui.md)")
    r.add_argument("--monitor-host", default=None, help="address the monitor binds with --ui (default 127.0.0.1)")
    r.add_argument("--port", type=port, default=None,
                   help="tablet port (default 8081; 0: any free port); with --ui the monitor on the one before")
    r.add_argument("--redo-gaze-calibration", action="store_true",
                   help="with gaze: in the study file, look at the targets again (a new calibration is added)")
    _execution(r, positive)
    r.set_defaults(func=_cmd_run)

    a = study_sub.add_parser("analyze", help="the paper's table, paired tests, effect sizes, preference, figure")
    a.add_argument("folder", type=Path, help="the --out folder of `empc study run`")
    a.add_argument("--out", type=Path, required=True, help="report folder")
    a.add_argument("--study", type=Path, default=None, help="the study file (default: the one the participants ran)")
    a.add_argument("--allow-incomplete", action="store_true",
                   help="leave out every participant or folder that disagrees with the enrolment register (a stray "
                        "or copied folder, a missing file, answers that differ from protocol.jsonl) instead of "
                        "stopping; the report lists them and why")
    a.add_argument("--no-progress", action="store_true")
    a.set_defaults(func=_cmd_analyze)

    g = study_sub.add_parser("gaze", help="the paper's gaze tables: hit rates and head pose, close vs deviated engagement")
    g.add_argument("folder", type=Path, help="the --out folder of `empc study run`")
    g.add_argument("--out", type=Path, required=True, help="report folder")
    g.add_argument("--study", type=Path, default=None, help="the study file (default: the one the participants ran)")
    g.add_argument("--threshold", type=fraction, default=None,
                   help="|g_t - g_des| above it is deviated (default: the study file's gaze.threshold, else 0.3)")
    g.add_argument("--max-gap", type=seconds, default=10.0,
                   help="report a face lost for longer than this many seconds (default 10)")
    g.add_argument("--allow-incomplete", action="store_true", help="as for analyze")
    g.set_defaults(func=_cmd_gaze)

    v = study_sub.add_parser("attach-video", help="a lab's own video of a run: head pose per frame, on the log's clock")
    v.add_argument("folder", type=Path, help="the --out folder of `empc study run`")
    v.add_argument("--participant", required=True)
    v.add_argument("--run", type=positive, required=True, help="the run's position K (run-K-CONDITION.jsonl)")
    v.add_argument("--video", type=Path, required=True)
    v.add_argument("--start", type=float, default=None,
                   help="the video's first frame on the log's clock (seconds since the epoch)")
    v.add_argument("--sync-at", type=float, default=None,
                   help="seconds into the video where the run's sync mark (the tablet's flash) is seen")
    v.add_argument("--tolerance", type=number(0, 3600, open_low=True, what="seconds"), default=1.0,
                   help="largest allowed clock mismatch [s] (default 1)")
    v.set_defaults(func=_cmd_attach_video)

    w = study_sub.add_parser("power", help="how often the differences come out significant with N simulated participants")
    w.add_argument("study", type=Path)
    w.add_argument("--simulated", type=positive, required=True, help="participants per simulated study")
    w.add_argument("--repeat", type=positive, default=20, help="simulated studies (default 20)")
    w.add_argument("--out", type=Path, default=None, help="write power.csv and power.md here")
    w.add_argument("--alpha", type=float, default=0.05)
    _execution(w, positive)
    w.set_defaults(func=_cmd_power)


def _execution(p: Any, positive: Any) -> None:
    """Where simulated participants run (docs/sweeps.md); none of it changes a result."""
    p.add_argument("--executor", default="process",
                   help="with --simulated: serial, process (the default), dask, or a plugin's")
    p.add_argument("--workers", type=positive, default=1, help="processes, or Dask workers (default 1)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="with --executor dask: a running scheduler")


def _check_execution(args: argparse.Namespace) -> None:
    if args.scheduler is not None and args.executor != "dask":
        raise ConfigError(f"--scheduler {args.scheduler}: only --executor dask joins a scheduler "
                          f"(got --executor {args.executor})")


def _cmd_run(args: argparse.Namespace) -> int:
    from .schema import load_study

    study = load_study(args.study)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out}: a file, not a folder: the study's participants each get a folder in it; "
                          "choose another --out")
    if args.simulated:
        if args.ui or args.host or args.port is not None or args.monitor_host:
            raise ConfigError("--simulated runs headless; --ui, --host, --port and --monitor-host are for a participant")
        from .runs import run_simulated

        _check_execution(args)
        _say_design(study, args.simulated)
        started = time.monotonic()
        run_simulated(study, args.study, args.out, args.simulated, progress=True, executor=args.executor,
                      workers=args.workers, scheduler=args.scheduler)
        print(f"wrote {args.out}/: {args.simulated} simulated participants in {time.monotonic() - started:.1f} s; "
              f"next: empc study analyze {args.out} --out REPORT_DIR")
        return 0
    if args.executor != "process" or args.workers != 1 or args.scheduler:
        raise ConfigError("--executor, --workers and --scheduler are for --simulated participants")
    if args.monitor_host and not args.ui:
        raise ConfigError("--monitor-host needs --ui")
    from ..operator_signals import operator_signals
    from .runs import run_person

    try:
        with operator_signals():  # Ctrl-C and SIGTERM end it, even started from a script with SIGINT ignored
            run_person(study, args.study, args.out, args.participant, host=args.host, port=args.port, ui=args.ui,
                       monitor_host=args.monitor_host, redo_gaze=args.redo_gaze_calibration)
    except KeyboardInterrupt as exc:  # (an OperatorSignal for SIGTERM) a run in progress was held first
        reason = getattr(exc, "reason", "") or "Ctrl-C in the terminal"
        print(f"{args.participant}: interrupted ({reason}): the robot was held where it is and will not move by "
              f"itself; what was done is in {Path(args.out) / args.participant}/; run the same command again to "
              "go on from there", file=sys.stderr, flush=True)
        return getattr(exc, "exit_code", 130)
    return 0


def _say_design(study: Any, n: int | None = None) -> None:
    """The counterbalancing and its block size on stderr; a warning naming the imbalance when
    ``n`` participants cannot fill complete blocks."""
    from .design import describe_design, planned_balance

    levels = study.between.levels if study.between else ()
    key = study.between.key if study.between else None
    print(f"counterbalancing: {describe_design(study.condition_names, levels, key)}", file=sys.stderr, flush=True)
    note = None if n is None else planned_balance(n, study.condition_names, levels)
    if note:
        print(f"warning: {note}", file=sys.stderr, flush=True)


def _cmd_analyze(args: argparse.Namespace) -> int:
    from .analysis import analyze

    summary = analyze(args.folder, args.out, args.study, allow_incomplete=args.allow_incomplete,
                      progress=not args.no_progress)
    for subject, problems in summary["left_out"].items():
        print(f"left out {subject}: " + "; ".join(problems), file=sys.stderr)
    if summary["balance"]["warning"]:
        print(f"warning: {summary['balance']['warning']}", file=sys.stderr)
    print(f"wrote {args.out}/: report.md, table.csv, tests.csv, responses.csv, preference.csv, queries.csv, "
          f"objective.csv, missing.csv, left_out.csv, fig_ratings.png, "
          + ("gaze.md, gaze_*.csv, fig_gaze.png, " if "gaze" in summary else "") + "MANIFEST.json")
    left = ", ".join(summary["left_out"])
    print(f"{summary['participants']} participants of {summary['enrolled']} enrolled"
          + (f" (left out: {left}; left_out.csv says why)" if left else "") + f", {summary['finished']} finished; preferred: "
          + ", ".join(f"{c} {n}" for c, n in summary["preference"].items())
          + (f"; {summary['missing_answers']} answers missing (missing.csv)" if summary["missing_answers"] else ""))
    print(f"counterbalancing: {summary['balance']['design']}")
    return 0


def _cmd_gaze(args: argparse.Namespace) -> int:
    from ..gaze.report import gaze_report
    from .analysis import _study_for

    threshold = args.threshold
    if threshold is None:
        _, study, _ = _study_for(args.folder, args.study) if args.folder.is_dir() else (None, None, None)
        threshold = study.gaze.threshold if study is not None and study.gaze is not None else 0.3
    summary = gaze_report(args.folder, args.out, args.study, threshold=threshold, max_gap_s=args.max_gap,
                          allow_incomplete=args.allow_incomplete)
    for problem in summary["problems"]:
        print(f"{problem[0]}: {problem[3]}: {problem[4]}", file=sys.stderr)
    pooled = summary["pooled"]
    c2 = pooled["chi2"]
    print(f"wrote {args.out}/: gaze.md, gaze_frames.csv, gaze_hits.csv, gaze_head_pose.csv, gaze_chi2.csv, "
          f"gaze_steps.csv, gaze_problems.csv, fig_gaze.png, MANIFEST.json")
    print(f"{summary['participants']} participants, {summary['frames']} frames; close / deviated frames with a face: "
          f"{pooled['hits']['close']['frames']} / {pooled['hits']['deviated']['frames']}; "
          + (f"chi2 = {c2['chi2']:.2f}, dof = {c2['dof']}, p = {c2['p']:.3g}" if c2["p"] is not None
             else f"no chi2 test ({c2['why']})"))
    return 0


def _cmd_attach_video(args: argparse.Namespace) -> int:
    from ..gaze.attach import attach_video

    path, summary = attach_video(args.folder, args.participant, args.run, args.video, start=args.start,
                                 sync_at=args.sync_at, tolerance_s=args.tolerance, progress=True)
    print(f"wrote {path}: {summary['frames']} frames, {summary['faces']} with a face; video start on the log's clock "
          f"{summary['start']:.3f}" + (f" (sync mark off by {summary['sync_offset_s']:+.3f} s)"
                                       if summary.get("sync_offset_s") is not None else ""))
    return 0


def _cmd_power(args: argparse.Namespace) -> int:
    from .power import power

    if not 0.0 < args.alpha < 1.0:
        raise ConfigError(f"--alpha {args.alpha}: give a number between 0 and 1")
    _check_execution(args)
    from .schema import load_study

    _say_design(load_study(args.study), args.simulated)
    table = power(args.study, args.simulated, args.repeat, alpha=args.alpha, out=args.out, progress=True,
                  executor=args.executor, workers=args.workers, scheduler=args.scheduler)
    for line in table:
        print(line)
    return 0


