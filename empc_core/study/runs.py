"""Running a study's participants: a person on the tablet (and the monitor), or simulated ones."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from .protocol import SimulatedAgent, TabletAgent, run_participant
from .schema import StudyConfig

__all__ = ["run_simulated", "run_person", "simulated_id"]


def simulated_id(index: int) -> str:
    """The folder of simulated participant ``index``: ``sim-001``, ``sim-002``, …"""
    return f"sim-{index + 1:03d}"


def _query_names(study: StudyConfig, source: str) -> list[str]:
    """The domain's query types, after what a rehearsal with simulated participants would not
    otherwise meet is checked, naming ``source``: every level of the study builds, the
    calibration's items and ``simulated.impacts`` name query types of the domain, and the
    study's own responder (the tablet, which a rehearsal replaces) takes its options."""
    from pydantic import ValidationError

    from ..config import format_validation_error
    from ..plugins import get_registry
    from ..runner import build_session
    from .protocol import condition_config

    levels = study.between.levels if study.between else [None]
    names: list[str] = []
    for level in levels:  # every level builds: a wrong plate is found before anybody starts
        cfg = condition_config(study, source, study.conditions[0].name, {}, 0, level,
                               responder={"name": "simulated_user", "options": {}})
        session = build_session(cfg, source)
        names = [q.name for q in session.queries]
        for item in study.calibration:
            if item.demo and item.demo not in names:
                raise ConfigError(f"{source}: calibration item {item.id!r}: demo {item.demo!r} is not a query type "
                                  f"of the domain; it has {names}")
            if item.maps_to.startswith("impacts.") and item.maps_to[8:] not in names:
                raise ConfigError(f"{source}: calibration item {item.id!r}: maps_to {item.maps_to!r} names no query "
                                  f"type of the domain; it has {names}")
        unknown = [q for q in study.simulated.impacts if q not in names]
        if unknown:
            raise ConfigError(f"{source}: simulated.impacts: {unknown[0]!r} is not a query type of the domain; it has "
                              f"{names}")
        own = condition_config(study, source, study.conditions[0].name, {}, 0, level).responder
        entry = get_registry().get("responder", own.name)
        if entry.options_model is not None:
            try:
                entry.options_model.model_validate(own.options)
            except ValidationError as exc:
                raise ConfigError(format_validation_error(exc, source, "run.responder.options.",
                                                          entry.options_model)) from None
    return names


def _simulate_one(item: tuple[StudyConfig, str, str, int, list[str]]) -> str:
    """One simulated participant (a module-level function: executors pickle it)."""
    study, study_path, out, index, names = item
    pid = simulated_id(index)
    run_participant(study, study_path, out, pid, SimulatedAgent(study, index, names))
    return pid


def run_simulated(study: StudyConfig, study_path: str | Path, out: str | Path, n: int, progress: bool = False,
                  executor: str = "serial", workers: int = 1, scheduler: str | None = None) -> list[str]:
    """Run ``n`` simulated participants (``sim-001`` …, numbers 0 … n − 1) through the whole
    protocol into ``out`` on ``executor`` (:func:`empc_core.executors.map_ordered`);
    participants already complete are skipped, an unfinished one resumes. Each participant's
    answers depend on their number alone, so the folder is the same on every executor."""
    from ..executors import map_ordered

    names = _query_names(study, str(study_path))
    items = [(study, str(study_path), str(out), i, names) for i in range(n)]
    return map_ordered(_simulate_one, items, executor, workers=workers, scheduler=scheduler,
                       progress="simulated participants" if progress else None)


TOKEN_FILE = "tablet.token"
"""A participant's tablet token, in their folder (owner-only), reused when the study resumes."""


def run_person(study: StudyConfig, study_path: str | Path, out: str | Path, pid: str, host: str | None = None,
               port: int | None = None, ui: bool = False, monitor_host: str | None = None,
               out_stream: Any = None, qr: bool = True, redo_gaze: bool = False) -> dict[str, Any]:
    """Participant ``pid``'s session on the participant's tablet (served here, its address and
    QR code printed), the operator's monitor too with ``ui``; resumes after the last completed
    part when run again."""
    from ..plugins import get_registry
    from ..run_control import RunControl
    from ..components import build_component
    from ..tablet import TabletResponder
    from ..tablet.access import qr_text
    from .store import check_participant_id

    check_participant_id(pid)
    out_stream = out_stream or sys.stdout
    source = str(study_path)
    _query_names(study, source)
    base = study.base_run(source)
    # the participant's token is kept in their folder (owner-only) and reused when the study
    # command is started again, so the page already open on their tablet reconnects by itself
    options = dict(base.responder.options)
    if base.responder.name == "tablet" and not options.get("token_file"):
        (Path(out) / pid).mkdir(parents=True, exist_ok=True)
        options["token_file"] = str(Path(out) / pid / TOKEN_FILE)
    tablet = build_component(get_registry(), "responder", "run.responder", base.responder.name, options, source)
    if not isinstance(tablet, TabletResponder):
        raise ConfigError(f"{source}: run.responder.name: a participant answers on the tablet; give 'tablet' "
                          f"(got {base.responder.name!r}), or run --simulated N")
    tablet.start(host, port)
    print(f"tablet:  {tablet.url}", file=out_stream, flush=True)
    if tablet.warning:
        print(tablet.warning, file=sys.stderr, flush=True)
    if qr:
        print("scan with the tablet to open it:\n" + qr_text(tablet.url), file=out_stream, flush=True)
    control = RunControl()
    tablet.use_control(control)
    monitor = None
    if ui:
        from ..plugins import load_robot
        from ..viz.monitor import MonitorObserver, MonitorOptions

        monitor = MonitorObserver(MonitorOptions(speed=0.0))
        monitor.robot_loader = load_robot
        monitor.start(monitor_host, None if port is None else (max(port - 1, 0) if port else 0))
        monitor.bind(None, control=control, tablet=tablet)
        print(f"monitor: {monitor.url}", file=out_stream, flush=True)

    def on_part(name: str, text: str) -> None:
        print(f"{pid}: {text}", file=out_stream, flush=True)
        if monitor is not None:
            monitor.set_protocol(f"{pid}, {text}")

    def session_hook(session: Any) -> None:
        if monitor is not None:
            session.observers.append(monitor)
            monitor.bind(session.domain, control=session.control, tablet=tablet)

    try:
        info = run_participant(study, study_path, out, pid, TabletAgent(tablet), control=control, on_part=on_part,
                               session_hook=session_hook, redo_gaze=redo_gaze)
    finally:
        tablet.close()
        if monitor is not None:
            monitor.close()
    print(f"{pid}: done; everything is in {Path(out) / pid}/", file=out_stream, flush=True)
    return info
