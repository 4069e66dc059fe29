"""The paper's simulation study: every method on every condition, seeded rollouts, and the
appendix sweeps (``paper-notes`` §6). ``run_simulation`` is what ``empc reproduce`` calls.

Not the user study (:mod:`empc_core.study`, ``empc study``): this is the simulated one, its
config a *simulation study* file (default ``empc_core/defaults/paper_sim.yaml``).
``empc_core.experiments.study`` is this module's former name (it re-exports these names under
their former ones too: ``StudyConfig``, ``run_study``, ``PAPER_STUDY``, …).

Every rollout goes through the same :class:`~empc_core.session.Session` as ``empc run``; the
rollout seeds are the same for every method, so methods meet the same skill outcomes and
confidence draws (common random numbers).
"""

from __future__ import annotations

import copy
import time
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ..config import DistinctFloats, format_validation_error, parse_run_config, read_yaml
from ..defaults import deep_merge
from ..errors import ConfigError
from ..shards import Condition, ExecutionSettings, canonical_json, run_conditions
from ..metrics import METRIC_NAMES

__all__ = ["SimulationConfig", "Job", "simulation_jobs", "job_label", "run_jobs", "run_simulation",
           "load_simulation_config", "load_study_file", "PAPER_SIMULATION"]

PAPER_SIMULATION = Path(__file__).resolve().parent.parent / "defaults" / "paper_sim.yaml"
"""The paper's simulation study, shipped in the package (``empc reproduce`` and ``empc compare``
use it unless given another), so both work from any directory."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Tune(_Strict):
    option: str = Field(description="policy option chosen per condition")
    values: DistinctFloats = Field(min_length=1)


class Method(_Strict):
    policy: str = Field(description="registered policy name")
    options: dict[str, Any] = Field(default_factory=dict)
    tune: Tune | None = None


class Grid(_Strict):
    g_des: DistinctFloats = Field(min_length=1)
    p_success: DistinctFloats = Field(min_length=1)
    tau_w: DistinctFloats = Field(min_length=1)


class Cell(_Strict):
    p_success: float
    tau_w: float


class Fig3b(_Strict):
    g_des: float


class ImpactSweep(_Strict):
    method: str
    hard: str
    easy: str
    values: DistinctFloats = Field(min_length=1)


class LambdaSweep(_Strict):
    method: str
    values: DistinctFloats = Field(min_length=1)


class Appendix(_Strict):
    query_impact: ImpactSweep
    lambda_g: LambdaSweep


class PaperCell(_Strict):
    g_des: float
    method: str
    engagement_acc: float
    workload_compliance: float
    satisfaction: float


class SimulationConfig(_Strict):
    base: dict[str, Any]
    rollouts: int = Field(ge=1)
    grid: Grid
    p_success_key: str
    methods: dict[str, Method] = Field(min_length=1)
    table1: Cell
    fig3b: Fig3b
    fig4a: list[str]
    fig4b: list[str]
    appendix: Appendix
    paper_table1: list[PaperCell] = Field(default_factory=list)
    table1_tolerance: float = Field(gt=0)
    significance_level: float = Field(gt=0, lt=1)

    @model_validator(mode="after")
    def _names(self) -> "SimulationConfig":
        known = set(self.methods)
        for where, names in (("fig4a", self.fig4a), ("fig4b", self.fig4b),
                             ("appendix.query_impact.method", [self.appendix.query_impact.method]),
                             ("appendix.lambda_g.method", [self.appendix.lambda_g.method])):
            bad = [n for n in names if n not in known]
            if bad:
                raise ValueError(f"{where} names unknown methods {bad}; methods are {sorted(known)}")
        # the tables read their points from the grid's results: a point off the grid has none
        grid = self.grid
        for where, value, axis, values in (("table1.p_success", self.table1.p_success, "p_success", grid.p_success),
                                           ("table1.tau_w", self.table1.tau_w, "tau_w", grid.tau_w),
                                           ("fig3b.g_des", self.fig3b.g_des, "g_des", grid.g_des)):
            if value not in values:
                raise ValueError(f"{where}: {value:g} is not on the grid (grid.{axis}: "
                                 f"{', '.join(f'{v:g}' for v in values)}); the table has no results there")
        return self


def load_study_file(path: str | Path, model: type[BaseModel]) -> Any:
    """A simulation study file (or another file of a ``base`` run and its methods, e.g. the
    transparency study's) read and validated with ``model``; its ``base`` is checked as a run
    config at once, so an error names the file."""
    data = read_yaml(path)
    try:
        cfg = model.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, str(path), model=model)) from None
    parse_run_config(cfg.base, f"{path}: base")  # fail early, with the file named
    return cfg


def load_simulation_config(path: str | Path) -> SimulationConfig:
    return load_study_file(path, SimulationConfig)


class Job(BaseModel):
    """One condition of one method variant: ``rollouts`` seeded runs of one run config."""

    key: tuple
    run: dict[str, Any]
    rollouts: int


def _set(d: dict[str, Any], dotted: str, value: Any) -> None:
    parts = dotted.split(".")
    for p in parts[:-1]:
        d = d.setdefault(p, {})
    d[parts[-1]] = value


def _run_config(cfg: SimulationConfig, method: Method, g_des: float, p: float, tau_w: float,
                options: dict[str, Any] | None = None, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    run = copy.deepcopy(cfg.base)
    run = deep_merge(run, {"policy": {"name": method.policy, "options": {**method.options, **(options or {})}},
                           "user": {"g_des": g_des, "tau_w": tau_w}})
    _set(run, cfg.p_success_key, p)
    return deep_merge(run, extra or {})


def simulation_jobs(cfg: SimulationConfig, rollouts: int) -> list[Job]:
    """Every job of the simulation study: the grid for each method (each tuned value for a tuned one),
    then the appendix sweeps."""
    jobs: list[Job] = []
    conditions = [(g, p, w) for g in cfg.grid.g_des for p in cfg.grid.p_success for w in cfg.grid.tau_w]
    for name, method in cfg.methods.items():
        variants = [((name,), None)] if method.tune is None else [
            ((name, v), {method.tune.option: v}) for v in method.tune.values]
        for label, options in variants:
            for g, p, w in conditions:
                jobs.append(Job(key=(label, g, p, w), run=_run_config(cfg, method, g, p, w, options), rollouts=rollouts))
    qi = cfg.appendix.query_impact
    for k in qi.values:
        for g, p, w in conditions:
            extra = {"user": {"impacts": {qi.hard: k, qi.easy: k / 2}}}
            jobs.append(Job(key=(("A2", k), g, p, w), run=_run_config(cfg, cfg.methods[qi.method], g, p, w, extra=extra),
                            rollouts=rollouts))
    for lam in cfg.appendix.lambda_g.values:
        for g, p, w in conditions:
            extra = {"engagement": {"lambda_g": lam}}
            jobs.append(Job(key=(("A3", lam), g, p, w),
                            run=_run_config(cfg, cfg.methods[cfg.appendix.lambda_g.method], g, p, w, extra=extra),
                            rollouts=rollouts))
    return jobs


def job_label(key: tuple) -> str:
    """How messages name a job: ``EMPC, g_des=0.5, p_success=0.8, tau_w=0.5`` (a tuned or
    swept value after the method)."""
    label, g, p, w = key
    name = label[0] if len(label) == 1 else f"{label[0]} {label[1]}"
    return f"{name}, g_des={g}" + (f", p_success={p}" if p is not None else "") + f", tau_w={w}"


def run_jobs(jobs: list[Job], out: str | Path, kind: str, command: str, settings: ExecutionSettings | None = None,
             progress: str | None = None, seeds_together: bool = False,
             source: str | None = None) -> dict[tuple, np.ndarray]:
    """Metrics of every rollout of every job, ``key -> array (rollouts, 4)`` in ``METRIC_NAMES``
    order, run as shards on ``settings``' executor (resuming what ``out/.shards`` holds of the
    same command); ``progress`` labels a bar (on stderr) counting rollouts; ``seeds_together``:
    see :func:`~empc_core.shards.run.run_conditions`. Before any rollout, every job's run config
    is checked and its components built once per distinct set
    (:func:`~empc_core.runner.check_components`): a bad one is a :class:`ConfigError` naming
    ``source`` (the files the jobs come from; default ``kind``) and the job.

    Jobs whose run configs are the same once merged over the defaults (a sweep value equal to
    the base, e.g. λ_g = 1/60) run once and share their rows."""
    from ..runner import check_components

    conditions: list[Condition] = []
    index: dict[str, int] = {}
    which = []
    built: set[str] = set()
    for job in jobs:
        cfg = parse_run_config(job.run, f"{source or kind} ({job_label(job.key)})")
        check_components(cfg, f"{source or kind} ({job_label(job.key)})", built)
        resolved = cfg.model_dump(mode="json")
        key = canonical_json([resolved, job.rollouts])
        if key not in index:
            index[key] = len(conditions)
            conditions.append(Condition(resolved, job.rollouts, job_label(job.key)))
        which.append(index[key])
    rows = run_conditions(conditions, out, kind, command, settings,
                          progress=None if progress is None else f"{progress} ({len(conditions)} distinct)",
                          seeds_together=seeds_together)
    return {job.key: rows[i][:, :len(METRIC_NAMES)] for job, i in zip(jobs, which)}


def run_simulation(config: str | Path | None, out: Path, rollouts: int | None = None,
                   settings: ExecutionSettings | None = None, progress: bool = True) -> dict[str, Any]:
    """Run the simulation study and write every table, figure and ``report.md`` into ``out``;
    the rollouts run as shards on ``settings``' executor (default: one local worker process),
    resuming what ``out/.shards`` holds of the same command."""
    from .outputs import write_outputs

    from ..atomic import begin_outputs

    path = Path(config) if config is not None else PAPER_SIMULATION
    cfg = load_simulation_config(path)
    begin_outputs(out)  # before any work: an unwritable --out is said at once
    n = rollouts if rollouts is not None else cfg.rollouts
    if n < 1:
        raise ConfigError(f"--rollouts must be ≥ 1, got {n}")
    jobs = simulation_jobs(cfg, n)
    settings = settings or ExecutionSettings()
    t0 = time.perf_counter()
    command = f"empc reproduce --config {path} --rollouts {n}"
    results = run_jobs(jobs, out, "reproduce", command, settings,
                       progress=f"reproduce: {len(jobs)} conditions × {n}" if progress else None, source=str(path))
    elapsed = time.perf_counter() - t0
    return write_outputs(cfg, results, Path(out), rollouts=n, elapsed_s=elapsed, settings=settings,
                         config_path=str(path))
