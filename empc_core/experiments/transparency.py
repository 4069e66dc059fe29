"""Transparent E-MPC against the paper's E-MPC and the baselines: ``empc compare --transparent``
(one run config's domain) and ``empc reproduce --transparent`` (the paper's grid of personas,
``p_success`` and ``τ_w``).

Transparent E-MPC (policy ``transparent_empc``, ``EMPCOptions.transparent``) plans over every
interaction whose answer matters — the task-assistive questions and the interactions that
change the plan or a parameter of the task, or explain without asking — and never over an
engagement-only ("fake") question, one that asks something and changes nothing. With the
paper's query set (a task-assistive drawing and an engagement-only shape question) it asks
exactly what NoFakeQueries asks; the two differ once a domain offers transparent interactions.

Every method meets the same seeds at every condition, so a method's rollout at (``g_des``,
``p_success``, ``τ_w``, seed) pairs with E-MPC's and with transparent E-MPC's there, and each
difference is tested pair by pair (:mod:`.paired`: the two-sided Wilcoxon signed-rank test,
Pratt's zeros, and the 95 % BCa bootstrap interval of the mean difference). Writes
``transparent.csv`` (per persona and ``τ_w``), ``transparent_pooled.csv`` (per persona),
``transparent_cost.csv`` (transparent E-MPC − E-MPC on each of the four metrics) and
``transparent.md``.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from .. import tables
from ..atomic import begin_outputs, finish_outputs, write_csv_atomic, write_text_atomic
from ..config import parse_run_config, read_yaml
from ..errors import ConfigError
from ..shards import ExecutionSettings
from ..study.schema import set_key
from .aggregate import METRIC_COLUMNS, StudyResults, metric_row
from ..metrics import METRIC_NAMES, METRICS
from .decision import classify
from .paired import PairedDifference, paired_difference
from .simulation import PAPER_SIMULATION as PAPER_STUDY, Grid, Job, Method, run_jobs
from .simulation import load_simulation_config as load_study_config
from .simulation import load_study_file

__all__ = ["TRANSPARENT_STUDY", "TRANSPARENT_METHOD", "TRANSPARENT_POLICY", "TransparencyConfig",
           "load_transparency_config", "with_transparent", "transparency_jobs", "run_transparent_compare",
           "run_transparency_study", "OUTPUT_FILES"]

TRANSPARENT_STUDY = Path(__file__).resolve().parent.parent / "defaults" / "transparent_sim.yaml"
"""The reproduce-style transparency study, shipped in the package (``empc reproduce --transparent``)."""

TRANSPARENT_METHOD = "TransparentEMPC"
TRANSPARENT_POLICY = "transparent_empc"
REFERENCE = "EMPC"

OUTPUT_FILES = ("transparent.csv", "transparent_pooled.csv", "transparent_cost.csv", "transparent_rollouts.csv",
                "transparent.md")

#: The non-inferiority margin of transparent E-MPC against E-MPC: 1 % of E-MPC's Satisfaction.
DEFAULT_MARGIN = 0.01

# the report's columns: Satisfaction first, then the other three in their declared order
_METRIC_LABELS = {m.name: m.short for m in sorted(METRICS, key=lambda m: m.name != "satisfaction")}


class TransparencyConfig(BaseModel):
    """The transparency study file (``empc_core/defaults/transparent_sim.yaml``): a base run,
    the grid, the methods; ``EMPC`` and ``TransparentEMPC`` must be among them."""

    model_config = ConfigDict(extra="forbid")

    base: dict[str, Any]
    rollouts: int = Field(ge=1)
    grid: Grid
    p_success_key: str
    methods: dict[str, Method] = Field(min_length=2)
    significance_level: float = Field(gt=0, lt=1)

    @model_validator(mode="after")
    def _names(self) -> "TransparencyConfig":
        missing = [m for m in (REFERENCE, TRANSPARENT_METHOD) if m not in self.methods]
        if missing:
            raise ValueError(f"methods must include {missing}; methods are {sorted(self.methods)}")
        return self


def load_transparency_config(path: str | Path) -> TransparencyConfig:
    return load_study_file(path, TransparencyConfig)


def with_transparent(methods: dict[str, Method]) -> dict[str, Method]:
    """``methods`` with ``TransparentEMPC`` right after ``EMPC`` (as given if already there)."""
    if TRANSPARENT_METHOD in methods:
        return dict(methods)
    if REFERENCE not in methods:
        raise ConfigError(f"the study's methods have no {REFERENCE!r} to compare with; methods are {sorted(methods)}")
    out: dict[str, Method] = {}
    for name, method in methods.items():
        out[name] = method
        if name == REFERENCE:
            out[TRANSPARENT_METHOD] = Method(policy=TRANSPARENT_POLICY)
    return out


def transparency_jobs(run: dict[str, Any], methods: dict[str, Method], g_values, tau_values, rollouts: int,
                      p_values=(None,), p_success_key: str | None = None,
                      retries: bool | None = None) -> list[Job]:
    """``compare``'s jobs for each ``p_success`` (set at ``p_success_key``; ``None``: the run's
    own), keyed ``(label, g_des, p_success, τ_w)``."""
    from types import SimpleNamespace

    from .compare import compare_jobs

    jobs = []
    for p in p_values:
        base = copy.deepcopy(run) if p is None else set_key(copy.deepcopy(run), p_success_key, p)
        for job in compare_jobs(base, SimpleNamespace(methods=methods), g_values, tau_values, rollouts, retries):
            label, g, _, w = job.key
            jobs.append(Job(key=(label, g, p, w), run=job.run, rollouts=rollouts))
    return jobs


class _Results:
    """Per-rollout metrics of every method at every condition, in pairing order."""

    def __init__(self, res: StudyResults, p_values, tau_values):
        self.res, self.p_values, self.tau_values = res, list(p_values), list(tau_values)

    def values(self, method: str, g: float, taus=None) -> np.ndarray:
        """Rollouts of ``method`` at persona ``g`` over ``taus`` (default all) and every
        ``p_success``, shape (N, 4): by ``τ_w``, then ``p_success``, then seed (pairs align)."""
        return np.concatenate([self.res.pooled(method, g, p, w)
                               for w in (self.tau_values if taus is None else taus) for p in self.p_values])


def _sat(values: np.ndarray) -> np.ndarray:
    return values[:, METRIC_NAMES.index("satisfaction")]


def _fmt_diff(d: PairedDifference | None) -> tuple[str, str]:
    if d is None:
        return "", ""
    return f"{d.mean:+.3f} [{d.lo:+.3f}, {d.hi:+.3f}]", f"{d.p:.2g}"


#: :func:`.decision.classify`'s words for transparent E-MPC − E-MPC.
_WORDS = {"better": "gains", "worse": "costs", "not worse": "not worse", "tie": "tie", "undecided": "undecided"}


def _verdict(d: PairedDifference, margin: float) -> str:
    """Transparent E-MPC − E-MPC by its interval alone (:func:`.decision.classify`): "gains" /
    "costs" where the 95 % interval lies above / below 0, "not worse" where it lies above −margin
    × E-MPC's mean, "tie" where every pair is identical, else "undecided"."""
    return _WORDS[classify(d, margin)[0]]


@dataclass
class _Tables:
    """What ``_write`` writes: the rows of the three CSVs and the lines of the report's tables."""

    header: list[str]
    rows: list[list] = field(default_factory=list)            # per persona and τ_w
    pooled_rows: list[list] = field(default_factory=list)     # per persona
    cost_rows: list[list] = field(default_factory=list)       # transparent − E-MPC per metric
    table: list[str] = field(default_factory=list)
    pooled_table: list[str] = field(default_factory=list)
    cost_table: list[str] = field(default_factory=list)
    #: (method, g_des) -> {reference: its paired Satisfaction difference, every τ_w pooled}
    pooled_diffs: dict[tuple[str, float], dict[str, PairedDifference | None]] = field(default_factory=dict)

    @property
    def pooled_header(self) -> list[str]:
        return [h for h in self.header if h != "tau_w"]


COST_HEADER = ["g_des", "tau_w", "metric", f"{TRANSPARENT_METHOD}_mean", f"{REFERENCE}_mean", "diff", "diff_lo_95",
               "diff_hi_95", "p_value", "verdict"]


def _method_cells(g: float, tau, m: str, v: np.ndarray, diffs: dict) -> tuple[list, str]:
    """A method's CSV row and table line at persona ``g`` and ``tau`` (``"all"``: pooled)."""
    cells = [g, tau, m, *metric_row(v)]
    for d in diffs.values():
        cells += [None, None, None, None] if d is None else [d.p, d.mean, d.lo, d.hi]
    line = tables.row([g, *([] if tau == "all" else [tau]), m, f"{float(_sat(v).mean()):.3f} ± {float(_sat(v).std()):.3f}",
                       *(f"{float(v[:, METRIC_NAMES.index(k)].mean()):.3f}"
                         for k in ("engagement_acc", "workload_compliance", "skill_success")),
                       *(cell for d in diffs.values() for cell in _fmt_diff(d))])
    return (cells if tau != "all" else cells[:1] + cells[2:]), line


def _cost_cells(g: float, tau, a: np.ndarray, b: np.ndarray, margin: float) -> tuple[list[list], str]:
    """Transparent E-MPC (``a``) − E-MPC (``b``) on each metric: CSV rows and a table line."""
    rows, by_metric = [], {}
    for i, k in enumerate(METRIC_NAMES):
        d = by_metric[k] = paired_difference(a[:, i], b[:, i])
        rows.append([g, tau, k, float(a[:, i].mean()), float(b[:, i].mean()), d.mean, d.lo, d.hi, d.p,
                     _verdict(d, margin)])
    line = tables.row([g, tau, *(f"{d.mean:+.3f} [{d.lo:+.3f}, {d.hi:+.3f}], p {d.p:.2g}"
                                 for d in (by_metric[k] for k in _METRIC_LABELS)),
                       _verdict(by_metric["satisfaction"], margin)])
    return rows, line


def _analyse(results: _Results, methods: list[str], g_values, margin: float) -> _Tables:
    """Every method against E-MPC and transparent E-MPC, per persona and ``τ_w`` and pooled."""
    refs = (REFERENCE, TRANSPARENT_METHOD)
    header = ["g_des", "tau_w", "method", *METRIC_COLUMNS]
    for ref in refs:
        header += [f"p_value_vs_{ref}", f"satisfaction_diff_vs_{ref}", f"diff_vs_{ref}_lo_95", f"diff_vs_{ref}_hi_95"]
    out = _Tables(header)
    for g in g_values:
        for taus in [[w] for w in results.tau_values] + [None]:
            tau = "all" if taus is None else taus[0]
            ref_sat = {r: _sat(results.values(r, g, taus)) for r in refs}
            for m in methods:
                v = results.values(m, g, taus)
                diffs = {r: (None if r == m else paired_difference(_sat(v), ref_sat[r])) for r in refs}
                row, line = _method_cells(g, tau, m, v, diffs)
                if taus is None:
                    out.pooled_diffs[(m, g)] = diffs
                    out.pooled_rows.append(row)
                    out.pooled_table.append(line)
                else:
                    out.rows.append(row)
                    out.table.append(line)
            rows, line = _cost_cells(g, tau, results.values(TRANSPARENT_METHOD, g, taus),
                                     results.values(REFERENCE, g, taus), margin)
            out.cost_rows += rows
            out.cost_table.append(line)
    return out


def _same_as(results: _Results, a: str, b: str, g_values) -> bool:
    """Whether ``a`` and ``b`` gave the same metrics in every rollout."""
    return all(np.array_equal(results.values(a, g), results.values(b, g)) for g in g_values)


def _write(out: Path, title: str, command: str, intro: str, results: _Results, methods: list[str], g_values,
           alpha: float, margin: float = DEFAULT_MARGIN) -> None:
    t = _analyse(results, methods, g_values, margin)
    begin_outputs(out)
    write_csv_atomic(out / "transparent.csv", t.header, t.rows, full_precision=True)
    write_csv_atomic(out / "transparent_pooled.csv", t.pooled_header, t.pooled_rows, full_precision=True)
    write_csv_atomic(out / "transparent_cost.csv", COST_HEADER, t.cost_rows, full_precision=True)
    write_csv_atomic(out / "transparent_rollouts.csv", ["g_des", "tau_w", "p_success", "method", "rollout",
                                                        *METRIC_NAMES], [
        [g, w, p, m, i, *[float(x) for x in row]]
        for g in g_values for w in results.tau_values for p in results.p_values for m in methods
        for i, row in enumerate(results.res.pooled(m, g, p, w))], full_precision=True)
    cols = ["Satisfaction", "Engagement Acc.", "Compliance", "Skill Success", "Δ vs EMPC", "p vs EMPC",
            "Δ vs TransparentEMPC", "p vs TransparentEMPC"]
    lines = [f"# {title}", "", f"`{command}`: {intro}", "",
             "## Where transparency costs Satisfaction", "",
             f"{TRANSPARENT_METHOD} − {REFERENCE}, paired by condition and seed: the mean difference with its 95 % "
             f"BCa interval and the two-sided Wilcoxon signed-rank p (reported beside the verdict, never deciding "
             f"it); verdict on Satisfaction by the interval alone (rules stated before the data): \"costs\" / "
             f"\"gains\" where it lies below / above 0 (superiority), \"not worse\" where it lies above "
             f"−{margin:.0%} of {REFERENCE}'s mean (non-inferiority), \"tie\" where every pair is identical, "
             "\"undecided\" where it is too wide for either.", "",
             *tables.head(["g_des", "tau_w", *_METRIC_LABELS.values(), "verdict"]), *t.cost_table, ""]
    if "NoFakeQueries" in methods:
        same = _same_as(results, TRANSPARENT_METHOD, "NoFakeQueries", g_values)
        lines += [(f"{TRANSPARENT_METHOD} and NoFakeQueries gave the same metrics in every rollout: the query set "
                   "offers no interaction that is transparent without being task-assistive, so the two plan "
                   "over the same actions.") if same else
                  (f"{TRANSPARENT_METHOD} and NoFakeQueries differ: the query set offers transparent "
                   "interactions that NoFakeQueries never asks."), ""]
    lines += ["## Per persona, every tau_w pooled", "", *tables.head(["g_des", "method", *cols]), *t.pooled_table, ""]
    for g in g_values:
        sat = {m: float(_sat(results.values(m, g)).mean()) for m in methods}
        best = max(methods, key=sat.get)
        others = [m for m in methods if m not in (REFERENCE, TRANSPARENT_METHOD)]
        best_other = max(others, key=sat.get) if others else None
        d = t.pooled_diffs[(TRANSPARENT_METHOD, g)][REFERENCE]
        line = (f"- g_des = {g}: {REFERENCE} {sat[REFERENCE]:.3f}, {TRANSPARENT_METHOD} {sat[TRANSPARENT_METHOD]:.3f} "
                f"(Δ {d.mean:+.3f} [{d.lo:+.3f}, {d.hi:+.3f}], p = {d.p:.2g})")
        if best_other is not None:
            e = t.pooled_diffs[(best_other, g)][TRANSPARENT_METHOD]
            line += (f"; best other {best_other} {sat[best_other]:.3f} ({best_other} − {TRANSPARENT_METHOD} "
                     f"{e.mean:+.3f}, p = {e.p:.2g})")
        lines.append(line + f"; best overall {best}.")
    lines += ["", "## Per persona and tau_w", "", *tables.head(["g_des", "tau_w", "method", *cols]), *t.table, ""]
    write_text_atomic(out / "transparent.md", "\n".join(lines) + "\n")
    finish_outputs(out, command, list(OUTPUT_FILES))


def run_transparent_compare(config: str | Path, out: Path, study_path: str | Path | None = None,
                            rollouts: int = 30, tau_w: list[float] | None = None,
                            settings: ExecutionSettings | None = None, progress: bool = True,
                            retries: bool | None = None, margin: float = DEFAULT_MARGIN) -> None:
    """``empc compare CONFIG --transparent``: the study's methods and ``TransparentEMPC`` on the
    run config's domain, for each persona and ``τ_w`` (default: every ``τ_w`` of the study's
    grid), at the run config's ``p_success``."""
    run = read_yaml(config)
    parse_run_config(run, str(config))
    study = load_study_config(PAPER_STUDY if study_path is None else study_path)
    methods = with_transparent(study.methods)
    begin_outputs(out)
    g_values, tau_values = study.grid.g_des, tau_w or study.grid.tau_w
    jobs = transparency_jobs(run, methods, g_values, tau_values, rollouts, retries=retries)
    from .compare import compare_command

    settings = settings or ExecutionSettings()
    command = compare_command(config, study_path, rollouts, tau_values if tau_w else None, retries, transparent=True)
    t0 = time.perf_counter()
    raw = run_jobs(jobs, out, "compare-transparent", command, settings,  # (as compare: the same seeds together)
                   progress=f"compare --transparent: {len(jobs)} conditions × {rollouts}" if progress else None,
                   seeds_together=True, source=f"{config} with the methods of {study_path or PAPER_STUDY}")
    elapsed = time.perf_counter() - t0
    res = StudyResults.from_jobs(raw, {m: s.tune.values for m, s in methods.items() if s.tune is not None})
    domain = run.get("domain", {}).get("name", "?")
    intro = (f"{rollouts} seeded rollouts per persona and tau_w ({', '.join(map(str, tau_values))}), the same seeds "
             f"for every method, each persona's g_des for the whole task, the run config's p_success; "
             f"{settings.describe()}, {elapsed:.1f} s.")
    _write(out, f"Transparent E-MPC against E-MPC and the baselines on `{domain}`",
           command.replace(" --simulation-study " + str(PAPER_STUDY), "") + f" --out {out}", intro,
           _Results(res, [None], tau_values), list(methods), g_values, study.significance_level, margin)


def run_transparency_study(out: Path, config: str | Path | None = None, rollouts: int | None = None,
                           settings: ExecutionSettings | None = None, progress: bool = True) -> None:
    """``empc reproduce --transparent``: the transparency study's methods over its whole grid
    (``g_des`` × ``p_success`` × ``τ_w``), paired by condition and seed."""
    path = Path(config) if config is not None else TRANSPARENT_STUDY
    cfg = load_transparency_config(path)
    begin_outputs(out)
    n = rollouts if rollouts is not None else cfg.rollouts
    jobs = transparency_jobs(cfg.base, cfg.methods, cfg.grid.g_des, cfg.grid.tau_w, n, p_values=cfg.grid.p_success,
                             p_success_key=cfg.p_success_key)
    settings = settings or ExecutionSettings()
    command = f"empc reproduce --transparent --config {path} --rollouts {n}"
    t0 = time.perf_counter()
    raw = run_jobs(jobs, out, "reproduce-transparent", command, settings,
                   progress=f"reproduce --transparent: {len(jobs)} conditions × {n}" if progress else None,
                   source=str(path))
    elapsed = time.perf_counter() - t0
    res = StudyResults.from_jobs(raw, {m: s.tune.values for m, s in cfg.methods.items() if s.tune is not None})
    intro = (f"{n} seeded rollouts per condition, the same seeds for every method; g_des "
             f"{cfg.grid.g_des}, p_success {cfg.grid.p_success}, tau_w {cfg.grid.tau_w} (a tuned method's value "
             f"chosen per condition); {settings.describe()}, {elapsed:.1f} s.")
    shown = command if config is not None else command.replace(f" --config {path}", "")
    _write(out, "Transparent E-MPC against E-MPC and the baselines: the paper's grid", shown + f" --out {out}",
           intro, _Results(res, cfg.grid.p_success, cfg.grid.tau_w), list(cfg.methods), cfg.grid.g_des,
           cfg.significance_level)
