"""The ``empc`` command: run, replay, reproduce, compare, robustness, sweep, plan, bench, plugins,
export, fake-robot, preflight, study."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from .compat import removed_message
from .errors import ConfigError, EmpcError, PluginContractError, WorkFailed
from .events import SESSION_END

__all__ = ["main"]


def _count(minimum: int):
    """An argparse type: an integer ≥ ``minimum``, refused naming the value and what is allowed."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{value} is not allowed; give a whole number ≥ {minimum}")
        return value

    parse.__name__ = f"integer ≥ {minimum}"
    return parse


_POSITIVE, _NATURAL = _count(1), _count(0)


class _RemovedOption(argparse.Action):
    """A removed option's former name (listed in :data:`empc_core.compat.REMOVED`): hidden from
    ``--help``, and refused naming the option to use instead."""

    def __init__(self, option_strings: list[str], dest: str, **kwargs):
        super().__init__(option_strings, argparse.SUPPRESS, nargs="?", default=argparse.SUPPRESS,
                         help=argparse.SUPPRESS)

    def __call__(self, parser, namespace, values, option_string=None):
        parser.error(removed_message(option_string, "option"))


def _port(text: str) -> int:
    value = _NATURAL(text)
    if value > 65535:
        raise argparse.ArgumentTypeError(f"{value} is not a port; give 0 (any free port) to 65535")
    return value


def _number(low: float, high: float, *, open_low: bool = False, what: str = "a number"):
    """An argparse type: a number in [``low``, ``high``] ((``low``, ``high``] with ``open_low``),
    refused (nan too) naming the value and what is allowed, as ``what``."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not (low < value <= high if open_low else low <= value <= high):  # also refuses nan
            interval = f"{'(' if open_low else '['}{low:g}, {high:g}]"
            raise argparse.ArgumentTypeError(f"{text} is not allowed; give {what} in {interval}")
        return value

    parse.__name__ = f"number in {'(' if open_low else '['}{low:g}, {high:g}]"
    return parse


_fraction = _number(0, 1)
_positive_float = _number(0, 100, open_low=True)
_nonnegative_float = _number(0, 3600, what="a number of seconds")


def _cmd_run(args: argparse.Namespace) -> int:
    from .export.cli import check_recording_options

    check_recording_options(args)  # --mcap, --pictures (docs/cli.md)

    cfg = _run_config(args)
    _check_run_files(args)
    session = _run_session(args, cfg)
    reported: list[bool] = []
    interrupted = 0  # the exit code of the operator's signal (130 Ctrl-C, 143 SIGTERM)

    def report(result) -> None:
        _report_run(args, result)
        reported.append(True)

    try:
        if args.ui:
            from .operator_signals import OperatorSignal, operator_signals
            from .viz.app import run_with_ui

            heard: list[int] = []
            with operator_signals():  # Ctrl-C and SIGTERM hold the arm, even if SIGINT came in ignored
                try:
                    result = run_with_ui(session, host=args.host, port=args.port, monitor_host=args.monitor_host,
                                         token_file=args.token_file, on_finished=report,
                                         on_signal=lambda exc: heard.append(getattr(exc, "exit_code", 130)))
                except OperatorSignal as exc:  # a second signal while the views were closing
                    result, heard = None, [exc.exit_code]
            if result is None:
                print(_INTERRUPTED, file=sys.stderr)
                interrupted = heard[0] if heard else 130
        else:
            from .operator_signals import operator_signals

            try:
                with operator_signals():  # Ctrl-C and SIGTERM hold the arm, even if SIGINT came in ignored
                    result = session.run()
            except KeyboardInterrupt as exc:  # the run was stopped before it ended (Session._end_early)
                print(_INTERRUPTED, file=sys.stderr)
                interrupted = getattr(exc, "exit_code", 130)
    except PluginContractError as exc:  # a plugin returned what the contract does not allow
        print(f"error: the run stopped: {exc}" + (f"; the session up to here is in {args.log}" if args.log else ""),
              file=sys.stderr)
        return 1
    except (EmpcError, BrokenPipeError):
        raise
    except Exception as exc:  # a plugin's bug: name the plugin; the append-only log stays intact
        print(f"error: the run stopped: {_culprit(exc)} raised {type(exc).__name__}: {exc}"
              + (f"; the session up to here is in {args.log}" if args.log else ""), file=sys.stderr)
        return 1
    finally:
        for obs in session.observers:
            obs.close()
        session.driver.close()  # the robot's link (a real arm's heartbeat stopped with the run)
    if interrupted:
        # everything is written and closed: no thread of the views may keep Ctrl-C waiting
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(interrupted)
    if not reported:
        report(result)
    if args.ui:
        # Everything is written and closed. viser's callback pool is joined at interpreter exit,
        # and a straggling browser callback must not keep a finished run alive after Ctrl-C.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0)
    return 0


def _run_config(args: argparse.Namespace):
    """The run config of ``empc run``, with ``--seed`` and ``--token-file`` applied; a
    :class:`ConfigError` when ``--token-file`` or ``safety.require_stop_device`` asks for a
    tablet the run does not serve."""
    from .config import load_run_config

    cfg = load_run_config(args.config)
    if args.seed is not None:
        cfg = cfg.model_copy(update={"seed": args.seed})
    if args.token_file is not None:
        if cfg.responder.name != "tablet" and not args.ui:
            raise ConfigError(f"--token-file: the run serves no tablet (responder {cfg.responder.name!r}); "
                              "give responder: tablet, or --ui")
        if cfg.responder.name == "tablet":
            responder = cfg.responder.model_copy(update={"options": {**cfg.responder.options,
                                                                      "token_file": str(args.token_file)}})
            cfg = cfg.model_copy(update={"responder": responder})
    if cfg.safety.require_stop_device and cfg.responder.name != "tablet" and not args.ui:
        raise ConfigError(f"{args.config}: safety.require_stop_device: true needs the participant's tablet to press "
                          "Stop, and this run serves none: give responder: tablet, or run with --ui")
    return cfg


def _check_run_files(args: argparse.Namespace) -> None:
    """Before the run, the files ``empc run`` writes: ``--log`` and ``--estimator-state`` can be
    written where they are named, neither is the config nor the other, and an existing ``--log``
    is a log of ``empc``'s (it is appended to): a wrong path loses nothing of what was there, and
    is not found only after the person's session. :class:`ConfigError` naming the flag, the path
    and what is allowed."""
    config = Path(args.config).resolve()
    named = [(flag, Path(p)) for flag, p in (("--log", args.log), ("--estimator-state", args.estimator_state)) if p]
    for flag, path in named:
        if path.resolve() == config:
            raise ConfigError(f"{flag} {path}: it is the run config itself; give another file")
        if path.is_dir() and flag != "--log":  # (a folder as --log: the log's own refusal, observers.JsonlLog)
            raise ConfigError(f"{flag} {path}: a folder, not a file; give a file's path")
        folder = next(p for p in path.resolve().parents if p.exists())
        if not folder.is_dir() or not os.access(folder, os.W_OK | os.X_OK):
            raise ConfigError(f"{flag} {path}: cannot be written ({folder} is not a folder this user can write); "
                              "give a path in a writable folder")
    if len(named) == 2 and named[0][1].resolve() == named[1][1].resolve():
        raise ConfigError(f"--log and --estimator-state are the same file ({args.log}); give each its own")
    if args.log and Path(args.log).is_file() and Path(args.log).stat().st_size:
        with open(args.log, "rb") as f:
            first = f.readline(1 << 20)
        try:
            event = json.loads(first)
        except (UnicodeDecodeError, ValueError):
            event = None
        if not isinstance(event, dict) or "event" not in event:
            raise ConfigError(f"--log {args.log}: the file exists and is not an empc log (its first line is not a "
                              "JSON event); --log appends to it, so give a new file or the log of earlier sessions")


def _check_saved_state(args: argparse.Namespace, state: dict | None, cfg) -> None:
    """A saved estimator state another registered estimator wrote is refused: this run's would
    start afresh and write over what that one learned of the person (:class:`ConfigError`)."""
    from .plugins import get_registry

    saved, wanted = (state or {}).get("estimator"), cfg.estimator.name
    if saved is None or saved == wanted or saved not in get_registry().names("estimator"):
        return
    raise ConfigError(f"--estimator-state {args.estimator_state}: it is the state of the estimator {saved!r}, and "
                      f"this run's is {wanted!r} (estimator.name in {args.config}); "
                      f"the run would start afresh and write over what {saved!r} learned: run with a config whose "
                      f"estimator is {saved!r}, or give another file")


def _run_session(args: argparse.Namespace, cfg):
    """The session of ``empc run``: the step table (unless ``--quiet``), the ``--log``, the
    recording options and the estimator's saved state (``--estimator-state``)."""
    from .export.cli import attach_recording
    from .observers import JsonlLog, JsonlLogOptions, StepTable
    from .runner import build_session

    extra = [] if args.quiet else [StepTable()]
    if args.log:
        extra.append(JsonlLog(JsonlLogOptions(path=args.log)))
    session = build_session(cfg, str(args.config), extra_observers=extra)
    attach_recording(args, session)
    if args.estimator_state is not None:
        from .estimators import read_profile

        session.estimator_state = read_profile(args.estimator_state)
        _check_saved_state(args, session.estimator_state, cfg)
    return session


def _report_run(args: argparse.Namespace, result) -> None:
    """The metrics, and the estimator's state saved: as soon as the run ends (with --ui,
    before the views are kept up until Ctrl-C)."""
    sys.stdout.flush()
    _print_metrics(result.metrics.as_dict())
    if args.estimator_state is not None and result.profile is not None:
        from .estimators import write_profile

        write_profile(args.estimator_state, result.profile)
        print(f"wrote the estimator's state ({result.profile.get('estimator')}) to {args.estimator_state}")
    sys.stdout.flush()


def _print_metrics(metrics: dict) -> None:
    """The four metrics, each a fraction in [0, 1] (higher is better), as ``run`` and ``replay`` show them."""
    from .metrics import METRIC_NAMES, metric

    print("\nmetrics (fractions in [0, 1], higher is better)")
    for key, value in metrics.items():
        m = metric(key) if key in METRIC_NAMES else None
        print(f"  {m.label if m else key:<20} {float(value):.3f}   {m.meaning if m else ''}")


_INTERRUPTED = ("interrupted: the arm was told to stop where it is and will not move by itself; check where it is "
                "(it may not be at its safe pose) before you move it")
"""What ``empc run`` says after Ctrl-C or SIGTERM (exit 130 or 143)."""


def _culprit(exc: BaseException) -> str:
    """The plugin whose code raised ``exc`` (innermost frame first), e.g. ``plugin 'feeding'``."""
    import traceback

    from .plugins import get_registry

    packages = {info.source.split(".")[0]: name for name, info in get_registry().plugins.items() if name != "empc"}
    for frame in reversed(traceback.extract_tb(exc.__traceback__)):
        parts = Path(frame.filename).parts
        for package, plugin in packages.items():
            if package in parts:
                return f"plugin {plugin!r} ({frame.filename}:{frame.lineno})"
    return "code outside any plugin"


def _cmd_replay(args: argparse.Namespace) -> int:
    from .observers import StepTable
    from .viz.replay import read_sessions

    sessions = read_sessions(args.log, check=True)
    index = len(sessions) if args.session is None else args.session
    if not 1 <= index <= len(sessions):
        raise EmpcError(f"{args.log}: --session {index}: the log holds sessions 1 to {len(sessions)}")
    events = sessions[index - 1]
    if args.ui:
        from .viz.replay import serve_replay

        serve_replay(events, host=args.host or "127.0.0.1", port=8080 if args.port is None else args.port)
        return 0
    table = StepTable()
    for event in events:
        table.on_event(event)
        if event["event"] == SESSION_END.name:
            _print_metrics(event["metrics"])
    table.close()
    return 0


def _cmd_plugins(args: argparse.Namespace) -> int:
    from .plugins import KINDS, PLURAL, get_registry

    reg = get_registry()
    if args.json:
        print(json.dumps([p.__dict__ for p in reg.plugins.values()], indent=2))
        return 0
    for info in reg.plugins.values():
        print(f"{info.name} {info.version} ({info.source})")
        if info.error:
            print(f"  FAILED: {info.error}")
        for kind in KINDS:
            names = info.registers.get(kind)
            if names:
                print(f"  {PLURAL[kind]}: {', '.join(sorted(names))}")
    return 1 if reg.failures else 0


def _cmd_plan(args: argparse.Namespace) -> int:
    from .planning import plan_from_json

    if args.state == "-":
        text = sys.stdin.read()
    else:
        path = Path(args.state)
        if path.is_dir():
            raise EmpcError(f"{path}: is a directory; give a JSON file (or - for stdin)")
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise EmpcError(f"{path}: cannot read: {exc.strerror}") from None
        except UnicodeDecodeError as exc:
            raise EmpcError(f"{path}: not UTF-8 text (byte {exc.start}); save the file as UTF-8") from None
    out = plan_from_json(text, source="<stdin>" if args.state == "-" else args.state)
    print(json.dumps(out, indent=None if args.compact else 2))
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench import run_bench

    rows = run_bench(instances=args.instances, large_instances=args.large_instances, seed=args.seed,
                     progress=True)
    if args.json:
        print(json.dumps(rows))
    else:
        for r in rows:
            print(r)
    return 0 if all(r["mismatches"] == 0 for r in rows) else 1


def _cmd_fake_robot(args: argparse.Namespace) -> int:
    from .rehearse.rehearsal import fake_robot_from, serve_fake_robot

    fake, what = fake_robot_from(args.config, args.robot, args.home, args.host, args.port, args.speed, args.watchdog,
                                 like=args.like, without=args.without or None, fault_topic_type=args.fault_type,
                                 status_messages=args.status_messages or None, state_hz=args.state_hz)
    camera = None
    if args.camera:
        from .rehearse.rehearsal import wrist_camera_from

        camera = wrist_camera_from(args.config, fake, rate_hz=args.camera_hz)
        what += f", with a wrist camera at {args.camera_hz:g} Hz on {camera.colour_topic}"
        camera.start()
    try:
        serve_fake_robot(fake, what)
    finally:
        if camera is not None:
            camera.close()
    return 0


def _add_execution_options(p: argparse.ArgumentParser) -> None:
    """``--executor``, ``--workers``, ``--scheduler``, ``--shard-size``, ``--fresh``: how a command
    runs many rollouts (docs/sweeps.md); none of them changes a result."""
    p.add_argument("--executor", default="process",
                   help="where the rollouts run: serial (this process), process (local processes, the default), "
                        "dask, or a plugin's (`empc plugins` lists them)")
    p.add_argument("--workers", type=_POSITIVE, default=1,
                   help="processes (process), or the workers of the local Dask cluster started (dask); default 1")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="with --executor dask: join the running Dask scheduler at ADDRESS (e.g. tcp://10.0.0.5:8786)")
    p.add_argument("--shard-size", type=_POSITIVE, default=None, metavar="N",
                   help="rollouts per shard at most (default 256); shards are kept in OUT/.shards to resume")
    p.add_argument("--fresh", action="store_true", help="remove the shards OUT/.shards holds and start afresh")


def _settings(args: argparse.Namespace):
    from .shards import DEFAULT_SHARD_SIZE, ExecutionSettings

    if args.scheduler is not None and args.executor != "dask":
        raise EmpcError(f"--scheduler {args.scheduler}: only --executor dask joins a scheduler "
                        f"(got --executor {args.executor})")
    return ExecutionSettings(args.executor, args.workers, args.scheduler,
                             args.shard_size or DEFAULT_SHARD_SIZE, args.fresh)


def _cmd_preflight(args: argparse.Namespace) -> int:
    from .drivers.preflight import preflight

    print(f"preflight of {args.config}", flush=True)
    checks, ok = preflight(args.config, say=lambda line: print(line, flush=True))
    failed = [c.name for c in checks if c.status != "ok"]
    print("ready: every check passed" if ok else f"not ready: {', '.join(failed)}", flush=True)
    return 0 if ok else 1


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .experiments.simulation import run_simulation

    from .experiments.report import claims_summary

    out = Path(args.out)
    if args.transparent:
        from .experiments.transparency import run_transparency_study

        run_transparency_study(out, config=args.config, rollouts=args.rollouts, settings=_settings(args),
                               progress=not args.no_progress)
        print(f"wrote {out}/: transparent.csv, transparent_pooled.csv, transparent_cost.csv, transparent_rollouts.csv, "
              "transparent.md, "
              "MANIFEST.json")
        return 0
    run_simulation(config=args.config, out=out, rollouts=args.rollouts, settings=_settings(args),
              progress=not args.no_progress)
    print(f"wrote {out}/: the CSVs and PNGs of every table and figure, report.md, MANIFEST.json")
    print(claims_summary(out / "report.md"))
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from .config import distinct
    from .experiments.compare import run_compare

    out = Path(args.out)
    if args.tau_w:
        try:
            distinct(args.tau_w)
        except ValueError as exc:
            raise ConfigError(f"--tau-w: {exc}") from None
    if args.transparent:
        from .experiments.transparency import run_transparent_compare

        run_transparent_compare(args.config, out, study_path=args.simulation_study, rollouts=args.rollouts,
                                tau_w=args.tau_w, settings=_settings(args), progress=not args.no_progress,
                                retries=args.retries, margin=args.margin)
        print(f"wrote {out}/transparent.csv, {out}/transparent_pooled.csv, {out}/transparent_cost.csv, "
              f"{out}/transparent_rollouts.csv, "
              f"{out}/transparent.md, {out}/MANIFEST.json")
        return 0
    run_compare(args.config, out, study_path=args.simulation_study, rollouts=args.rollouts, tau_w=args.tau_w,
                settings=_settings(args), progress=not args.no_progress, retries=args.retries, margin=args.margin)
    print(f"wrote {out}/compare.csv, {out}/compare_rollouts.csv, {out}/compare.md, {out}/MANIFEST.json")
    return 0


def _cmd_robustness(args: argparse.Namespace) -> int:
    from .experiments.robustness_report import run_robustness
    from .shards import ExecutionSettings

    if args.scheduler is not None and args.executor != "dask":
        raise EmpcError(f"--scheduler {args.scheduler}: only --executor dask joins a scheduler "
                        f"(got --executor {args.executor})")
    out = Path(args.out)
    checks = run_robustness(out, rollouts=args.rollouts, config=args.config,
                            settings=ExecutionSettings(args.executor, args.workers, args.scheduler),
                            progress=not args.no_progress, seeds=args.seed)
    print(f"wrote {out}/: robustness CSVs, robustness.png, report.md, MANIFEST.json")
    met = [t["met"] for t in checks.get("targets", [])]
    print(f"the robustness targets: {sum(met)} of {len(met)} met (report.md says which and by how much)")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from .sweep import run_sweep

    out = Path(args.out)
    done = run_sweep(args.sweep, out, rollouts=args.rollouts, settings=_settings(args), progress=not args.no_progress)
    print(f"wrote {out}/sweep.csv ({done['rollouts']} rollouts), {out}/sweep_summary.csv ({done['points']} points), "
          f"{out}/MANIFEST.json")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """``empc``'s parser: its own commands (:data:`_COMMANDS`), ``study``, ``export``, then the
    plugins' commands."""
    parser = argparse.ArgumentParser(prog="empc", description="Engagement-aware human-in-the-loop robotics (E-MPC).")
    sub = parser.add_subparsers(dest="command", required=True)
    for add_parser in _COMMANDS:
        add_parser(sub)

    from .export.cli import add_export_parser
    from .study.cli import add_study_parser

    add_study_parser(sub, _POSITIVE, _port, _number)
    add_export_parser(sub, _POSITIVE)
    _add_plugin_commands(parser, sub)
    return parser


def _add_run_parser(sub: "argparse._SubParsersAction") -> None:
    p = sub.add_parser("run", help="run one YAML-configured task")
    p.add_argument("config", type=Path)
    p.add_argument("--seed", type=_NATURAL, default=None, help="override the config's seed (≥ 0)")
    p.add_argument("--log", type=Path, default=None, help="append the session as JSON Lines to this file")
    p.add_argument("--quiet", action="store_true", help="print only the metrics")
    p.add_argument("--estimator-state", type=Path, default=None, metavar="FILE",
                   help="the engagement estimator starts from the state it saved for this person (if the file "
                        "exists) and saves what it learned there after the run (written atomically; docs/model.md)")
    p.add_argument("--user-profile", action=_RemovedOption)
    from .export.cli import add_recording_options

    add_recording_options(p)
    p.add_argument("--ui", action="store_true",
                   help="serve the monitor (PORT) and the tablet (PORT + 1) in the browser (docs/ui.md)")
    p.add_argument("--host", default=None,
                   help="address the participant's tablet binds with --ui, e.g. this machine's LAN address "
                        "(default 127.0.0.1; docs/ui.md)")
    p.add_argument("--monitor-host", default=None,
                   help="address the operator's monitor binds with --ui (default 127.0.0.1)")
    p.add_argument("--port", type=_port, default=None,
                   help="monitor port with --ui, the tablet on the next (default 8080 and 8081; 0: any free ports)")
    p.add_argument("--token-file", type=Path, default=None, metavar="FILE",
                   help="keep the tablet's token in FILE (owner-only; made when missing), so a page left open "
                        "reconnects when the run is started again (docs/ui.md, Safety)")
    p.set_defaults(func=_cmd_run)


def _add_replay_parser(sub: "argparse._SubParsersAction") -> None:
    p = sub.add_parser("replay", help="replay a JSON Lines session log (in the monitor with --ui)")
    p.add_argument("log", type=Path)
    p.add_argument("--session", type=_POSITIVE, default=None, help="which session of the log, from 1 (default: the last)")
    p.add_argument("--ui", action="store_true", help="serve the monitor with a step slider (docs/ui.md)")
    p.add_argument("--host", default=None, help="address the monitor binds with --ui (default 127.0.0.1)")
    p.add_argument("--port", type=_port, default=None, help="monitor port with --ui (default 8080; 0: any free port)")
    p.set_defaults(func=_cmd_replay)


def _add_reproduce_parser(sub: "argparse._SubParsersAction") -> None:
    p = sub.add_parser("reproduce", help="the paper's simulation study: tables, figures, report")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--config", type=Path, default=None,
                   help="simulation study file (default: the packaged paper_sim.yaml)")
    p.add_argument("--rollouts", type=_POSITIVE, default=None, help="seeded rollouts per condition (default: the config's)")
    p.add_argument("--transparent", action="store_true",
                   help="the transparency study instead: E-MPC, transparent E-MPC and the baselines on the paper's "
                        "grid, paired p-values (--config default: empc_core/defaults/transparent_sim.yaml)")
    _add_execution_options(p)
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=_cmd_reproduce)


def _add_compare_parser(sub: "argparse._SubParsersAction") -> None:
    p = sub.add_parser("compare", help="E-MPC against the baselines on any run config's domain")
    p.add_argument("config", type=Path, help="run config (its domain, responder, task...)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--simulation-study", type=Path, default=None, metavar="FILE",
                   help="the methods and personas: a simulation study file (default: the paper's, "
                        "empc_core/defaults/paper_sim.yaml)")
    p.add_argument("--study", action=_RemovedOption)
    p.add_argument("--rollouts", type=_POSITIVE, default=30,
                   help="seeded rollouts per persona and tau_w (default 30: compare.md says where the intervals are "
                        "still wider than the margin)")
    p.add_argument("--margin", type=_fraction, default=0.01,
                   help="non-inferiority margin of E-MPC against each method, a share of its Satisfaction (default 0.01)")
    p.add_argument("--tau-w", type=_fraction, nargs="+", default=None,
                   help="workload limits (default: Table I's; with --transparent every tau_w of the study's grid)")
    p.add_argument("--transparent", action="store_true",
                   help="add transparent E-MPC (no engagement-only questions) and compare every method with E-MPC "
                        "and with it, per persona and tau_w (transparent.csv, transparent.md)")
    retry = p.add_mutually_exclusive_group()
    retry.add_argument("--retries-in-prediction", dest="retries", action="store_const", const=True, default=None,
                       help="E-MPC and its ablations expect the forced queries of retries (docs/model.md)")
    retry.add_argument("--one-attempt-prediction", dest="retries", action="store_const", const=False,
                       help="E-MPC and its ablations with the paper's one-attempt prediction")
    _add_execution_options(p)
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=_cmd_compare)


def _add_robustness_parser(sub: "argparse._SubParsersAction") -> None:
    p = sub.add_parser("robustness", help="E-MPC when the calibration is wrong: estimators, CSVs, figure, report")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--rollouts", type=_POSITIVE, default=None, help="seeded rollouts per cell (default: the config's, 30)")
    p.add_argument("--config", type=Path, default=None,
                   help="robustness config (default: the packaged empc_core/defaults/robustness.yaml)")
    p.add_argument("--seed", type=_NATURAL, nargs="+", default=None, metavar="S",
                   help="first seed of each seed set: the grid runs on the rollouts S .. S + N - 1 of each "
                        "(default: the config's evaluation seeds, 1000 1100 1200)")
    p.add_argument("--executor", default="process",
                   help="where the rollouts run: serial, process (the default), dask, or a plugin's")
    p.add_argument("--workers", type=_POSITIVE, default=1, help="processes, or the local Dask cluster's workers")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="with --executor dask: join this scheduler")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=_cmd_robustness)


def _add_sweep_parser(sub: "argparse._SubParsersAction") -> None:
    p = sub.add_parser("sweep", help="a grid or random sample over any run-config keys (docs/sweeps.md)")
    p.add_argument("sweep", type=Path, help="sweep file (base run config, swept key paths, rollouts)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--rollouts", type=_POSITIVE, default=None, help="seeded rollouts per point (default: the file's)")
    _add_execution_options(p)
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=_cmd_sweep)


def _add_plan_parser(sub: "argparse._SubParsersAction") -> None:
    p = sub.add_parser("plan", help="one E-MPC decision from a JSON state (docs/cli.md)")
    p.add_argument("state", nargs="?", default="-", help="JSON file, or - for stdin")
    p.add_argument("--compact", action="store_true", help="one-line JSON")
    p.set_defaults(func=_cmd_plan)


def _add_bench_parser(sub: "argparse._SubParsersAction") -> None:
    p = sub.add_parser("bench", help="exact solver against vectorised enumeration")
    p.add_argument("--json", action="store_true")
    p.add_argument("--instances", type=_POSITIVE, default=1000, help="random instances at the two small sizes")
    p.add_argument("--large-instances", type=_POSITIVE, default=20, help="random instances at the two large sizes")
    p.add_argument("--seed", type=_NATURAL, default=0)
    p.set_defaults(func=_cmd_bench)


def _add_fake_robot_parser(sub: "argparse._SubParsersAction") -> None:
    p = sub.add_parser("fake-robot", help="a fake robot on loopback to rehearse the ros2 driver on (not ROS; "
                                          "docs/robots.md)")
    p.add_argument("config", type=Path, nargs="?", default=None,
                   help="a run config with a ros2 driver: its arm, home pose, address and names (optional)")
    p.add_argument("--robot", default=None, help="registered robot (default: the config's domain's, or kinova_gen3)")
    p.add_argument("--home", type=float, nargs="+", default=None, metavar="RAD",
                   help="the arm's joint positions at the start [rad] (default: the domain's home pose)")
    p.add_argument("--host", default=None, help="loopback address to bind (default: the config's, or 127.0.0.1)")
    p.add_argument("--port", type=_port, default=None, help="port (default: the config's, or 9090; 0: any free one)")
    p.add_argument("--speed", type=_positive_float, default=1.0, help="play trajectories this many times faster")
    p.add_argument("--watchdog", type=_nonnegative_float, default=None, metavar="S",
                   help="the robot-side watchdog (ros2/empc_watchdog) cancels the goals after S seconds without a "
                        "heartbeat (0: no watchdog; default: its heartbeat_timeout_s, 0.4)")
    p.add_argument("--like", choices=("kortex", "plain"), default=None,
                   help="kortex (default): ros2_kortex behind rosbridge 2.1, its wrapped joints and quirks; plain: "
                        "an idealised robot")
    p.add_argument("--without", nargs="+", default=None, metavar="PART",
                   choices=("rosapi", "joint_states", "fault_topic", "trajectory_action", "watchdog", "cancel"),
                   help="leave parts out, to see what empc preflight says: rosapi, joint_states, fault_topic, "
                        "trajectory_action, watchdog, cancel")
    p.add_argument("--fault-type", default=None, metavar="TYPE",
                   help="the fault topic's type (default example_interfaces/msg/Bool, as picknik_reset_fault_"
                        "controller)")
    p.add_argument("--status-messages", action="store_true",
                   help="answer a type conflict with a rosbridge status message (rosbridge 2.1 only logs it)")
    p.add_argument("--state-hz", type=_number(1, 2000, what="a rate [Hz]"), default=None,
                   help="joint states per second (default 1000, the controller's rate)")
    p.add_argument("--camera", action="store_true",
                   help="also publish a wrist camera looking at the config's plate, drawn from the arm's "
                        "camera_color_frame as it moves (the gen3_vision preset's topics; docs/perception.md)")
    p.add_argument("--camera-hz", type=_number(0.1, 30, what="a rate [Hz]"), default=5.0,
                   help="wrist camera frames per second (default 5)")
    p.set_defaults(func=_cmd_fake_robot)


def _add_preflight_parser(sub: "argparse._SubParsersAction") -> None:
    p = sub.add_parser("preflight", help="check the ros2 driver's robot before a session (docs/robots.md)")
    p.add_argument("config", type=Path, help="a run config with a ros2 driver")
    p.set_defaults(func=_cmd_preflight)


def _add_plugins_parser(sub: "argparse._SubParsersAction") -> None:
    p = sub.add_parser("plugins", help="installed plugins and what each registers")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_cmd_plugins)


# empc's own commands, in the order `empc --help` lists them (then study, export and the plugins')
_COMMANDS = (_add_run_parser, _add_replay_parser, _add_reproduce_parser, _add_compare_parser, _add_robustness_parser,
             _add_sweep_parser, _add_plan_parser, _add_bench_parser, _add_fake_robot_parser, _add_preflight_parser,
             _add_plugins_parser)


def _add_plugin_commands(parser: argparse.ArgumentParser, sub: "argparse._SubParsersAction") -> None:
    """The commands plugins register (``empc_register_commands``), after empc's own: a name of
    one of those, or a factory that raises, is left out with a note on stderr naming the plugin."""
    from .plugins import get_registry

    registry = get_registry()
    own = set(sub.choices)
    for name in registry.names("command"):
        entry = registry.get("command", name)
        if name in own:
            print(f"note: plugin {entry.plugin!r} registers the command {name!r}, which is empc's own: left out",
                  file=sys.stderr)
            continue
        doc = (entry.factory.__doc__ or "").strip().splitlines()
        p = sub.add_parser(name, help=getattr(entry.factory, "help", None) or (doc[0] if doc else None))
        try:
            run = entry.factory(p)
            if not callable(run):
                raise TypeError(f"it returned {type(run).__name__}, not the function that runs the command")
        except Exception as exc:  # one plugin's command must not take the command line down
            sub._name_parser_map.pop(name, None)
            sub._choices_actions[:] = [a for a in sub._choices_actions if a.dest != name]
            print(f"note: plugin {entry.plugin!r}: command {name!r} left out: {type(exc).__name__}: {exc}",
                  file=sys.stderr)
            continue
        p.set_defaults(func=run)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command in ("run", "replay") and not args.ui and (
            args.host is not None or args.port is not None or getattr(args, "monitor_host", None) is not None):
        parser.error("--host, --monitor-host and --port need --ui")
    try:
        return args.func(args)
    except WorkFailed as exc:  # a task failed in a worker: not the user's input
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except EmpcError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `empc run … | head`: the reader has what it wanted
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # no second error while Python flushes stdout at exit
        return 0


if __name__ == "__main__":
    sys.exit(main())
