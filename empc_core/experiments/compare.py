"""``empc compare``: the paper's comparison on any domain — every method of a study config
against E-MPC, for each persona ``g_des`` and workload limit ``τ_w``, on one run config.

The run config gives the domain (and everything else); the study config (default
``empc_core/defaults/paper_sim.yaml``) gives the methods, their tuning grids and the personas. A
persona's ``g_des`` holds for the whole task: the run config's ``user.g_des_schedule`` is left
out (it would change the persona midway). Every method meets the same seeds, so each is
compared with E-MPC pair by pair (:mod:`.paired`: the Wilcoxon signed-rank test and a bootstrap
interval of the mean difference). Writes ``compare.csv`` and ``compare.md`` into the output
directory.
"""

from __future__ import annotations

import copy
import time
from itertools import product
from pathlib import Path
from typing import Any

import numpy as np

from .. import tables
from ..atomic import begin_outputs, finish_outputs, write_csv_atomic, write_text_atomic
from ..config import parse_run_config, read_yaml
from ..defaults import deep_merge
from ..metrics import metric
from .aggregate import METRIC_COLUMNS, StudyResults, metric_row
from .decision import classify
from .paired import PairedDifference, flipped, paired_difference
from ..shards import ExecutionSettings
from .simulation import PAPER_SIMULATION, Job, load_simulation_config, run_jobs

__all__ = ["compare_jobs", "compare_command", "prediction_flag", "run_compare", "cell_verdict", "DEFAULT_ROLLOUTS",
           "DEFAULT_MARGIN", "ROLLOUT_HEADER"]

#: ``empc compare``'s default rollouts per persona and τ_w: enough for the 95 % intervals of
#: the paired differences to be narrower than the margin in most cells (``compare.md`` says where
#: not, and how many the interval's half-width asks for).
DEFAULT_ROLLOUTS = 30

#: The non-inferiority margin of E-MPC against each method: 1 % of that method's Satisfaction.
DEFAULT_MARGIN = 0.01

#: compare_rollouts.csv: every rollout's metrics at full precision (the inputs of every interval and p).
ROLLOUT_HEADER = ["g_des", "tau_w", "method", "rollout"]


def cell_verdict(d: PairedDifference, margin: float) -> tuple[str, str]:
    """E-MPC against one method from ``d`` = that method − E-MPC (paired): :func:`.decision.classify`
    of E-MPC − the method, ``(verdict, rule)``; the margin a share of the method's mean."""
    return classify(flipped(d), margin)


#: The metrics of compare.md's table, in its column order.
_MD_METRICS = ("satisfaction", "engagement_acc", "workload_compliance", "skill_success")


def _retry_options(policy: str, retries: bool | None) -> dict[str, Any]:
    """``{"retries_in_prediction": retries}`` for a policy whose options have it (E-MPC and its
    ablations), else nothing; ``retries=None`` leaves every policy as the study gives it."""
    if retries is None:
        return {}
    from ..plugins import get_registry

    model = get_registry().get("policy", policy).options_model
    return {"retries_in_prediction": retries} if model is not None and "retries_in_prediction" in model.model_fields else {}


def compare_jobs(run: dict[str, Any], study, g_values, tau_values, rollouts: int,
                 retries: bool | None = None) -> list[Job]:
    """One job per method variant (each tuned value), persona and workload limit; ``retries``
    sets E-MPC's ``retries_in_prediction`` (``None``: as the study gives it)."""
    jobs = []
    run = {**run, "user": {k: v for k, v in (run.get("user") or {}).items() if k != "g_des_schedule"}}
    for name, method in study.methods.items():
        variants = [((name,), {})] if method.tune is None else [
            ((name, v), {method.tune.option: v}) for v in method.tune.values]
        for (label, options), g, w in product(variants, g_values, tau_values):
            cfg = deep_merge(copy.deepcopy(run), {
                "policy": {"name": method.policy, "options": {**method.options, **options,
                                                              **_retry_options(method.policy, retries)}},
                "user": {"g_des": g, "tau_w": w}})
            jobs.append(Job(key=(label, g, None, w), run=cfg, rollouts=rollouts))
    return jobs


def prediction_flag(retries: bool | None) -> str:
    """The command-line flag that sets E-MPC's prediction (``""``: as the study file gives it)."""
    return "" if retries is None else (" --retries-in-prediction" if retries else " --one-attempt-prediction")


def compare_command(config: str | Path, study_path: str | Path | None, rollouts: int, tau_values: list | None,
                    retries: bool | None, transparent: bool = False) -> str:
    """The ``empc compare`` command a comparison's outputs record (its shards are named by it);
    ``tau_values`` None when the default ``τ_w`` was used."""
    return (f"empc compare {config}" + (" --transparent" if transparent else "")
            + f" --simulation-study {study_path or PAPER_SIMULATION} --rollouts {rollouts}"
            + (f" --tau-w {' '.join(map(str, tau_values))}" if tau_values is not None else "")
            + prediction_flag(retries))


def run_compare(config: str | Path, out: Path, study_path: str | Path | None = None,
                rollouts: int = DEFAULT_ROLLOUTS, tau_w: list[float] | None = None,
                settings: ExecutionSettings | None = None, progress: bool = True, retries: bool | None = None,
                margin: float = DEFAULT_MARGIN) -> list[list]:
    """Run the comparison and write ``compare.csv``, ``compare_rollouts.csv`` and ``compare.md``;
    returns the CSV rows. Each method is decided against E-MPC by :func:`cell_verdict` with
    ``margin``. The rollouts run as shards on ``settings``' executor, resuming what
    ``out/.shards`` holds of the same command."""
    if not 0 <= margin < 1:
        raise ValueError(f"compare: the margin is a share of a method's Satisfaction in [0, 1), got {margin}")
    run = read_yaml(config)
    parse_run_config(run, str(config))  # fail early, naming the file
    study = load_simulation_config(PAPER_SIMULATION if study_path is None else study_path)
    begin_outputs(out)  # before any work: an unwritable --out is said at once
    g_values = study.grid.g_des
    tau_values = tau_w or [study.table1.tau_w]
    jobs = compare_jobs(run, study, g_values, tau_values, rollouts, retries)
    flag = prediction_flag(retries)
    settings = settings or ExecutionSettings()
    command = compare_command(config, study_path, rollouts, tau_values if tau_w else None, retries)
    t0 = time.perf_counter()
    raw = run_jobs(jobs, out, "compare", command, settings,  # (every method meets the same seeds: run them together)
                   progress=f"compare: {len(jobs)} conditions × {rollouts}" if progress else None, seeds_together=True,
                   source=f"{config} with the methods of {study_path or PAPER_SIMULATION}")
    elapsed = time.perf_counter() - t0
    tuned = {m: spec.tune.values for m, spec in study.methods.items() if spec.tune is not None}
    res = StudyResults.from_jobs(raw, tuned)
    methods = list(study.methods)
    rows, diffs, verdicts = _compare_rows(res, methods, g_values, tau_values, margin)
    begin_outputs(out)
    write_csv_atomic(out / "compare.csv", _HEADER, rows, full_precision=True)
    _write_rollouts(out, res, methods, g_values, tau_values)
    domain = run.get("domain", {}).get("name", "?")
    intro = (f"`empc compare {config} --out {out} --rollouts {rollouts}"
             + (f" --tau-w {' '.join(map(str, tau_values))}" if tau_w else "") + flag
             + (f" --margin {margin:g}" if margin != DEFAULT_MARGIN else "") + f" {settings.describe()}`: "
             f"{rollouts} seeded rollouts per persona and tau_w ({', '.join(map(str, tau_values))}), the same seeds "
             f"for every method, each persona's g_des for the whole task; {elapsed:.1f} s. ")
    lines = (_md_head(domain, intro, margin) + _md_table(rows, diffs, verdicts) + [""]
             + [_md_verdict(res, methods, g, diffs, verdicts, margin, rollouts * len(tau_values)) for g in g_values])
    write_text_atomic(out / "compare.md", "\n".join(lines) + "\n")
    finish_outputs(out, f"empc compare {config} --rollouts {rollouts}{flag}",
                   ["compare.csv", "compare_rollouts.csv", "compare.md"])
    return rows


#: compare.csv: per persona and method, the metrics and E-MPC's verdict against the method.
_HEADER = ["g_des", "method", *METRIC_COLUMNS, "p_value_vs_EMPC", "satisfaction_diff_vs_EMPC", "diff_lo_95",
           "diff_hi_95", "verdict", "rule"]


def _paired_sat(res: StudyResults, m: str, g: float, tau_values: list) -> np.ndarray:
    """Satisfaction of every rollout of ``m`` at ``g``, by ``τ_w`` then seed (pairs align)."""
    return np.concatenate([res.satisfaction(m, g, tau_w=w) for w in tau_values])


def _compare_rows(res: StudyResults, methods: list[str], g_values, tau_values: list,
                  margin: float) -> tuple[list[list], dict[tuple, Any], dict[tuple, tuple[str, str]]]:
    """The rows of ``compare.csv``, and by ``(method, g_des)`` each method's paired difference
    from E-MPC and E-MPC's verdict."""
    rows = []
    diffs: dict[tuple, Any] = {}
    verdicts: dict[tuple, tuple[str, str]] = {}
    for g in g_values:
        ref = _paired_sat(res, "EMPC", g, tau_values)
        for m in methods:
            d = None if m == "EMPC" else diffs.setdefault((m, g), paired_difference(_paired_sat(res, m, g, tau_values),
                                                                                    ref))
            v = None if d is None else verdicts.setdefault((m, g), cell_verdict(d, margin))
            rows.append([g, m, *metric_row(res.pooled(m, g)), None if d is None else d.p,
                         None if d is None else d.mean, None if d is None else d.lo, None if d is None else d.hi,
                         None if v is None else v[0], None if v is None else v[1]])
    return rows, diffs, verdicts


def _write_rollouts(out: Path, res: StudyResults, methods: list[str], g_values, tau_values: list) -> None:
    """``compare_rollouts.csv``: every rollout's metrics (:data:`ROLLOUT_HEADER`)."""
    from ..metrics import METRIC_NAMES

    write_csv_atomic(out / "compare_rollouts.csv", ROLLOUT_HEADER + list(METRIC_NAMES), [
        [g, w, m, i, *[float(x) for x in values]]
        for g in g_values for w in tau_values for m in methods
        for i, values in enumerate(res.pooled(m, g, tau_w=w))], full_precision=True)


def _md_head(domain: str, intro: str, margin: float) -> list[str]:
    """compare.md's title, what was run (``intro``), the decision rule and the table's header."""
    return [f"# E-MPC against the baselines on `{domain}`", "",
            intro + "Each method against EMPC "
            "pair by pair (seed and tau_w): Δ = its mean Satisfaction minus EMPC's with the 95 % bootstrap interval, "
            "p the two-sided Wilcoxon signed-rank test, reported beside the verdict, never deciding it. **Decision "
            "rule** (stated before the data), on E-MPC − the method's interval alone: *better* when it lies above 0 "
            f"(superiority), *not worse* when above −{margin:.0%} of the method's mean (non-inferiority), *worse* "
            "when below 0, *undecided* when too wide for either; a *tie* when every pair is identical (E-MPC and "
            "the method took the same decisions in every run), which is neither a win nor a loss.", "",
            *tables.head(["g_des", "method", *(metric(m).short for m in _MD_METRICS), "Δ vs EMPC", "p vs EMPC",
                          "E-MPC is"])]


def _md_table(rows: list[list], diffs: dict[tuple, Any], verdicts: dict[tuple, tuple[str, str]]) -> list[str]:
    """compare.md's table rows: per persona and method, the metrics and the difference from E-MPC."""
    lines = []
    for r in rows:
        row = dict(zip(_HEADER, r))
        d = diffs.get((row["method"], row["g_des"]))
        lines.append(tables.row([row["g_des"], row["method"], f"{row['satisfaction_mean']:.3f} ± {row['satisfaction_std']:.3f}",
                                 f"{row['engagement_acc_mean']:.3f}", f"{row['workload_compliance_mean']:.3f}",
                                 f"{row['skill_success_mean']:.3f}",
                                 "" if d is None else f"{d.mean:+.3f} [{d.lo:+.3f}, {d.hi:+.3f}]",
                                 "" if d is None else f"{d.p:.2g}",
                                 "" if d is None else verdicts[(row["method"], row["g_des"])][0]]))
    return lines


def _md_verdict(res: StudyResults, methods: list[str], g: float, diffs: dict[tuple, Any],
                verdicts: dict[tuple, tuple[str, str]], margin: float, n_pairs: int) -> str:
    """compare.md's line for persona ``g``: E-MPC's Satisfaction, the headline, each verdict, and
    for an undecided method how many pairs would narrow its interval enough."""
    sat = {m: float(res.satisfaction(m, g).mean()) for m in methods}
    others = [m for m in methods if m != "EMPC"]
    by = {v: [m for m in others if verdicts[(m, g)][0] == v] for v in ("better", "not worse", "tie", "worse",
                                                                        "undecided")}
    parts = [f"{k} {', '.join(v)}" for k, v in by.items() if v]
    wide = [_too_wide(m, diffs[(m, g)], margin, n_pairs) for m in by["undecided"]]
    return (f"- g_des = {g}: E-MPC {sat['EMPC']:.3f}; {_headline(by)}. Per method: {'; '.join(parts)}."
            + (f" At {n_pairs} pairs the interval is too wide to decide against " + "; ".join(wide) + "."
               if wide else ""))


def _headline(by: dict[str, list[str]]) -> str:
    """E-MPC against every other method at one persona, from the methods by verdict."""
    if by["worse"]:
        return "E-MPC is below " + ", ".join(by["worse"])
    if by["undecided"]:
        return "undecided: E-MPC is not shown better or not worse than " + ", ".join(by["undecided"])
    if not by["not worse"] and not by["tie"]:
        return "E-MPC is better than every other method"
    if not by["not worse"]:
        return "E-MPC is better than every method it differs from, and tied with " + ", ".join(by["tie"])
    return "E-MPC is not worse than every method (within the margin), better than " + (", ".join(by["better"]) or "none")


def _too_wide(m: str, d: PairedDifference, margin: float, n_pairs: int) -> str:
    """Why method ``m`` is undecided: its interval's half-width against the margin, and the
    pairs that would be needed (the half-width shrinking as 1/√n)."""
    delta = margin * abs(d.reference + d.mean)
    hw = (d.hi - d.lo) / 2
    return (f"{m}: half-width {hw:.4f} against a margin of {delta:.4f}, about "
            f"{int(np.ceil(n_pairs * (hw / delta) ** 2)) if delta else 'unbounded'} pairs needed")
