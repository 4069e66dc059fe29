"""``empc compare``: the paper's comparison on any domain — every method of a study config
against E-MPC, for each persona ``g_des`` and workload limit ``τ_w``, on one run config.

The run config gives the domain (and everything else); the study config (default
``empc_core/defaults/paper_sim.yaml``) gives the methods, their tuning grids and the personas. Writes
``compare.csv`` and ``compare.md`` into the output directory.
"""

from __future__ import annotations

import copy
import time
from pathlib import Path
from typing import Any

from ..atomic import begin_outputs, finish_outputs, write_csv_atomic, write_text_atomic
from ..config import parse_run_config, read_yaml
from ..defaults import deep_merge
from .aggregate import METRIC_COLUMNS, StudyResults, mann_whitney, metric_row
from ..shards import ExecutionSettings
from .study import PAPER_STUDY, Job, load_study_config, run_jobs

__all__ = ["compare_jobs", "run_compare"]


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
    for name, method in study.methods.items():
        variants = [((name,), {})] if method.tune is None else [
            ((name, v), {method.tune.option: v}) for v in method.tune.values]
        for label, options in variants:
            for g in g_values:
                for w in tau_values:
                    cfg = deep_merge(copy.deepcopy(run), {
                        "policy": {"name": method.policy, "options": {**method.options, **options,
                                                                      **_retry_options(method.policy, retries)}},
                        "user": {"g_des": g, "tau_w": w}})
                    jobs.append(Job(key=(label, g, None, w), run=cfg, rollouts=rollouts))
    return jobs


def run_compare(config: str | Path, out: Path, study_path: str | Path | None = None,
                rollouts: int = 10, tau_w: list[float] | None = None, settings: ExecutionSettings | None = None,
                progress: bool = True, retries: bool | None = None) -> list[list]:
    """Run the comparison and write ``compare.csv`` and ``compare.md``; returns the CSV rows. The
    rollouts run as shards on ``settings``' executor, resuming what ``out/.shards`` holds of the
    same command."""
    run = read_yaml(config)
    parse_run_config(run, str(config))  # fail early, naming the file
    study = load_study_config(PAPER_STUDY if study_path is None else study_path)
    begin_outputs(out)  # before any work: an unwritable --out is said at once
    g_values = study.grid.g_des
    tau_values = tau_w or [study.table1.tau_w]
    jobs = compare_jobs(run, study, g_values, tau_values, rollouts, retries)
    flag = "" if retries is None else (" --retries-in-prediction" if retries else " --one-attempt-prediction")
    settings = settings or ExecutionSettings()
    command = (f"empc compare {config} --study {study_path or PAPER_STUDY} --rollouts {rollouts}"
               + (f" --tau-w {' '.join(map(str, tau_values))}" if tau_w else "") + flag)
    t0 = time.perf_counter()
    raw = run_jobs(jobs, out, "compare", command, settings,
                   progress=f"compare: {len(jobs)} conditions × {rollouts}" if progress else None)
    elapsed = time.perf_counter() - t0
    tuned = {m: spec.tune.values for m, spec in study.methods.items() if spec.tune is not None}
    res = StudyResults.from_jobs(raw, tuned)
    methods = list(study.methods)
    header = ["g_des", "method", *METRIC_COLUMNS, "p_value_vs_EMPC"]
    rows = []
    for g in g_values:
        ref = res.satisfaction("EMPC", g)
        for m in methods:
            p = None if m == "EMPC" else mann_whitney(ref, res.satisfaction(m, g))
            rows.append([g, m, *metric_row(res.pooled(m, g)), p])
    begin_outputs(out)
    write_csv_atomic(out / "compare.csv", header, rows)
    domain = run.get("domain", {}).get("name", "?")
    lines = [f"# E-MPC against the baselines on `{domain}`", "",
             f"`empc compare {config} --out {out} --rollouts {rollouts}"
             + (f" --tau-w {' '.join(map(str, tau_values))}" if tau_w else "") + flag + f" {settings.describe()}`: "
             f"{rollouts} seeded rollouts per persona and tau_w ({', '.join(map(str, tau_values))}), the same seeds "
             f"for every method; {elapsed:.1f} s. Satisfaction p-values: two-sided Mann-Whitney U against EMPC.", "",
             "| g_des | method | Satisfaction | Engagement Acc. | Compliance | Skill Success | p vs EMPC |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        d = dict(zip(header, r))
        p = d["p_value_vs_EMPC"]
        lines.append(f"| {d['g_des']} | {d['method']} | {d['satisfaction_mean']:.3f} ± {d['satisfaction_std']:.3f} | "
                     f"{d['engagement_acc_mean']:.3f} | {d['workload_compliance_mean']:.3f} | {d['skill_success_mean']:.3f} | "
                     f"{'' if p is None else f'{p:.2g}'} |")
    lines.append("")
    for g in g_values:
        sat = {m: float(res.satisfaction(m, g).mean()) for m in methods}
        best = max((m for m in methods if m != "EMPC"), key=sat.get)
        if abs(sat["EMPC"] - sat[best]) <= 1e-12:
            verdict = "E-MPC ties (the same Satisfaction)"
        else:
            verdict = "E-MPC's advantage " + ("holds" if sat["EMPC"] > sat[best] else "does not hold")
        lines.append(f"- g_des = {g}: E-MPC {sat['EMPC']:.3f}, best other {best} {sat[best]:.3f} — {verdict}.")
    write_text_atomic(out / "compare.md", "\n".join(lines) + "\n")
    finish_outputs(out, f"empc compare {config} --rollouts {rollouts}{flag}", ["compare.csv", "compare.md"])
    return rows
