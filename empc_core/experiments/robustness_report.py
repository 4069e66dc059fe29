"""The tables, the figure and the report of ``empc robustness`` (from its rollouts' rows).

Every comparison of two methods is paired: within a seed set every method meets the same seeds,
so rollout ``i`` of one and rollout ``i`` of the other form a pair (:mod:`.paired`: the Wilcoxon
signed-rank test and a bootstrap interval of the mean difference). Each target is checked in
every seed set, and the no-harm test at ``f = 1`` also over the sets pooled.
"""

from __future__ import annotations

import time
from itertools import product
from pathlib import Path
from typing import Any

import numpy as np

from .. import tables
from ..atomic import begin_outputs, finish_outputs, write_csv_atomic, write_text_atomic
from ..control import forget
from ..shards import ExecutionSettings
from ..metrics import METRIC_NAMES, metric
from .decision import Rule, Verdict, decide
from .paired import PairedDifference, paired_difference
from .robustness import (TRUE_STATE, Cell, RobustnessConfig, load_robustness_config, robustness_cells, run_cells,
                         seed_role, seed_sets)

__all__ = ["run_robustness", "rules", "FILES", "OPEN_LOOP", "PARTICLE", "WITH_TRUE_STATE", "POOLED"]

FILES = ["robustness.csv", "robustness_differences.csv", "robustness_rollouts.csv", "robustness_error.csv",
         "robustness_sessions.csv", "robustness_targets.csv", "robustness.png", "report.md"]

#: robustness_targets.csv: one row per target and where it was checked, with the rule that decided it.
TARGET_HEADER = ["target", "seed_set", "factor", "g_des", "met", "rule", "satisfaction_diff_mean", "diff_lo_95",
                 "diff_hi_95", "bound", "p_wilcoxon", "value"]

OPEN_LOOP = "EMPC[open_loop]"
PARTICLE = "EMPC[particle]"
WITH_TRUE_STATE = f"EMPC[{TRUE_STATE}]"
POOLED = "pooled"


def _gather(cells: list[Cell], results: list[list[dict]]) -> dict[tuple, list[dict]]:
    """Rows by ``(method, f, g_des, seed_set)``, rollouts in seed order."""
    out: dict[tuple, list[dict]] = {}
    for cell, rows in zip(cells, results):
        out.setdefault((cell.method, cell.factor, cell.g_des, cell.seed_set), []).extend(rows)
    return out


def _errors(rows: list[dict]) -> tuple[float, float]:
    """RMSE of the estimate of ``g`` and the share of steps whose interval covers the true ``g``."""
    err = np.concatenate([r["error"] for r in rows])
    cov = np.concatenate([_covered(r) for r in rows])
    if np.all(np.isnan(err)):
        return float("nan"), float("nan")
    return float(np.sqrt(np.nanmean(err**2))), float(np.mean(cov))


def _covered(row: dict) -> np.ndarray:
    """Per step, whether the interval covered the true ``g`` (within 1e-9; :func:`.run_cell`)."""
    return row["covered"]


def _sat(rows: list[dict]) -> np.ndarray:
    return np.array([r["satisfaction"] for r in rows])


def _p(p: float | None) -> str | None:
    """p-values keep three significant digits (the CSV writer's six decimals would round 1e-10 to 0)."""
    return None if p is None else f"{p:.3g}"


class _Rows:
    """First-session rows by ``(method, f, g_des, seed set)``, with ``seed set = POOLED`` the
    sets concatenated in order (pairs stay aligned: every method has the same sets and seeds)."""

    def __init__(self, by: dict[tuple, list[dict]], sets: list[int]):
        self.sets = sets
        self.first = {k: [r for r in v if r["session"] == 1] for k, v in by.items()}
        self.all = by
        self._diffs: dict[tuple, PairedDifference | None] = {}  # (the tables, the checks and the report ask again)
        self.groups = sets + ([POOLED] if len(sets) > 1 else [])  # each seed set, then pooled when there are two or more
        self.everything = POOLED if len(sets) > 1 else sets[0]  # every seed set's rollouts

    def get(self, method: str, f: float, g: float, s, session: int | None = 1) -> list[dict] | None:
        src = self.first if session == 1 else self.all
        keys = self.sets if s == POOLED else [s]
        if any((method, f, g, k) not in src for k in keys):
            return None
        rows = [r for k in keys for r in src[(method, f, g, k)]]
        return rows if session in (1, None) else [r for r in rows if r["session"] == session]

    def diff(self, method: str, reference: str, f: float, g: float, s) -> PairedDifference | None:
        """The paired difference of first-session Satisfaction, ``method − reference`` (each
        computed once: it is deterministic, its bootstrap seeded)."""
        key = (method, reference, f, g, s)
        if key not in self._diffs:
            a, b = self.get(method, f, g, s), self.get(reference, f, g, s)
            self._diffs[key] = None if a is None or b is None or method == reference else paired_difference(
                _sat(a), _sat(b))
        return self._diffs[key]


def run_robustness(out: Path, rollouts: int | None = None, config: str | Path | None = None,
                   settings: ExecutionSettings | None = None, progress: bool = True,
                   seeds: list[int] | None = None) -> dict[str, Any]:
    """Run the grid in every seed set (``seeds``: their first seeds, default the config's) and
    write :data:`FILES`, then ``MANIFEST.json`` last; returns the checks (``{"targets": [...]}``,
    each with ``met``)."""
    cfg = load_robustness_config(config)
    n = rollouts or cfg.rollouts
    sets = list(seeds) if seeds else list(cfg.seeds)
    seed_sets(sets, n, "--seed")  # before any work
    begin_outputs(out)
    settings = settings or ExecutionSettings()
    cells = robustness_cells(cfg, n, seeds=sets)
    t0 = time.perf_counter()
    results = run_cells(cells, settings.executor, settings.workers, settings.scheduler, progress)
    elapsed = time.perf_counter() - t0
    forget()  # (the rollouts' solved problems: in one process, the report reuses their memory)
    rows = _Rows(_gather(cells, results), sets)
    methods = list(dict.fromkeys(c.method for c in cells))
    estimators = [m for m in methods if m.startswith("EMPC[")]
    _write_cells(out, cfg, rows, methods, estimators)
    _write_differences(out, cfg, rows, methods)
    _write_rollouts(out, rows)
    err_rows = _write_error(out, cfg, rows, estimators)
    sess_rows = _write_sessions(out, cfg, rows, estimators)
    _figure(out / "robustness.png", cfg, rows, err_rows, sess_rows, methods, estimators)
    checks = _checks(cfg, rows)
    _write_targets(out, checks)
    checks["seed_role"] = seed_role(sets, n, cfg.design_seeds)
    command = (f"empc robustness --out {out} --rollouts {n} --seed {' '.join(map(str, sets))}"
               + (f" --config {config}" if config else "") + f" --executor {settings.executor} --workers {settings.workers}")
    write_text_atomic(out / "report.md", _report(cfg, n, command, elapsed, rows, sess_rows, checks, methods))
    finish_outputs(out, command, FILES)
    return checks


def _write_cells(out: Path, cfg: RobustnessConfig, rows: _Rows, methods: list[str], estimators: list[str]) -> None:
    """``robustness.csv``: per seed set, f, g_des and method, the metrics' mean and std, the
    estimate's error and the paired differences against open_loop and the true state."""
    header = ["seed_set", "factor", "g_des", "method"] + [f"{m}_{s}" for m in METRIC_NAMES for s in ("mean", "std")] + [
        "g_rmse", "interval_coverage", "satisfaction_diff_vs_open_loop", "p_vs_open_loop",
        "satisfaction_diff_vs_true_state", "p_vs_true_state"]
    table = []
    for s, f, g, m in product(rows.sets, cfg.factors, cfg.g_des, methods):
        rs = rows.get(m, f, g, s)
        metrics = [v for name in METRIC_NAMES for v in (float(np.mean([r[name] for r in rs])),
                                                        float(np.std([r[name] for r in rs])))]
        rmse, cov = _errors(rs) if m in estimators else (None, None)
        d_ol, d_ts = rows.diff(m, OPEN_LOOP, f, g, s), rows.diff(m, WITH_TRUE_STATE, f, g, s)
        table.append([s, f, g, m, *metrics, rmse, cov, None if d_ol is None else d_ol.mean,
                      None if d_ol is None else d_ol.p, None if d_ts is None else d_ts.mean,
                      None if d_ts is None else d_ts.p])
    write_csv_atomic(out / "robustness.csv", header, table, full_precision=True)


def _write_differences(out: Path, cfg: RobustnessConfig, rows: _Rows, methods: list[str]) -> None:
    """``robustness_differences.csv``: every method's paired difference against open_loop and
    the true state, per seed set (and pooled), f and g_des."""
    diff_rows = []
    for s, f, g, ref, m in product(rows.groups, cfg.factors, cfg.g_des, (OPEN_LOOP, WITH_TRUE_STATE), methods):
        d = rows.diff(m, ref, f, g, s)
        if d is not None:
            diff_rows.append([s, f, g, m, ref, d.n, d.mean, d.lo, d.hi, d.relative, d.p])
    write_csv_atomic(out / "robustness_differences.csv",
                     ["seed_set", "factor", "g_des", "method", "reference", "pairs", "satisfaction_diff_mean",
                      "diff_lo_95", "diff_hi_95", "relative_diff", "p_wilcoxon"], diff_rows, full_precision=True)


def _write_rollouts(out: Path, rows: _Rows) -> None:
    """``robustness_rollouts.csv``: one row per rollout and session."""
    write_csv_atomic(out / "robustness_rollouts.csv",
                     ["seed_set", "factor", "g_des", "method", "rollout", "session", *METRIC_NAMES, "g_rmse",
                      "interval_coverage", "calibration_share"],
                     [[s, f, g, m, r["rollout"], r["session"], *[float(r[k]) for k in METRIC_NAMES], *_errors([r]),
                       r.get("calibration_share")] for (m, f, g, s), rs in rows.all.items() for r in rs],
                     full_precision=True)


def _write_error(out: Path, cfg: RobustnessConfig, rows: _Rows, estimators: list[str]) -> list[list[Any]]:
    """``robustness_error.csv``: per f and estimator, the mean absolute error of the estimate
    of ``g`` and the intervals' coverage at each step (first sessions, the seed sets pooled)."""
    err_rows = []
    for f, m in product(cfg.factors, estimators):
        rs = [r for g in cfg.g_des for r in rows.get(m, f, g, rows.everything)]
        err = np.stack([r["error"] for r in rs])
        cov = np.stack([_covered(r) for r in rs])
        for t in range(err.shape[1]):
            err_rows.append([f, m, t + 1, float(np.mean(np.abs(err[:, t]))), float(np.mean(cov[:, t]))])
    write_csv_atomic(out / "robustness_error.csv", ["factor", "method", "t", "g_abs_error_mean", "interval_coverage"],
                     err_rows, full_precision=True)
    return err_rows


def _write_sessions(out: Path, cfg: RobustnessConfig, rows: _Rows, estimators: list[str]) -> list[list[Any]]:
    """``robustness_sessions.csv``: per f, g_des and estimator, each consecutive session's
    Satisfaction and estimate error (the seed sets pooled)."""
    sess_rows = []
    for f, g, m, k in product(cfg.factors, cfg.g_des, estimators, range(1, cfg.sessions + 1)):
        rs = rows.get(m, f, g, rows.everything, session=k)
        rmse, cov = _errors(rs)
        sess_rows.append([f, g, m, k, float(np.mean(_sat(rs))), float(np.std(_sat(rs))), rmse, cov])
    write_csv_atomic(out / "robustness_sessions.csv",
                     ["factor", "g_des", "method", "session", "satisfaction_mean", "satisfaction_std", "g_rmse",
                      "interval_coverage"], sess_rows, full_precision=True)
    return sess_rows


def _write_targets(out: Path, checks: dict[str, Any]) -> None:
    """``robustness_targets.csv``: one row per target checked (:data:`TARGET_HEADER`)."""
    write_csv_atomic(out / "robustness_targets.csv", TARGET_HEADER, [
        [t["target"], t["seed_set"], t.get("factor"), t.get("g_des"), t["met"], t["rule"], t.get("diff"), t.get("lo"),
         t.get("hi"), t.get("bound"), t.get("p_wilcoxon"), t.get("value")] for t in checks["targets"]],
        full_precision=True)


def _set_name(s) -> str:
    return "pooled" if s == POOLED else f"seeds {s}"


def rules(cfg: RobustnessConfig) -> dict[str, Rule]:
    """The decision rule of each target, from the config's targets (stated before the data)."""
    tg = cfg.targets
    return {"no_harm": Rule("non_inferiority", tg.no_harm), "learns": Rule("superiority", 0.0),
            "near_true_state": Rule("non_inferiority", 1.0 - tg.true_state_share)}


def _target(kind: str, s, f, g, v: Verdict, extra: str = "") -> dict[str, Any]:
    d = v.difference
    return {"target": kind, "seed_set": s, "factor": f, "g_des": g, "met": v.met, "rule": v.rule.describe(),
            "diff": d.mean, "lo": d.lo, "hi": d.hi, "bound": v.bound, "p_wilcoxon": d.p,
            "text": extra + v.text()}


def _checks(cfg: RobustnessConfig, rows: _Rows) -> dict[str, Any]:
    """The robustness targets, each decided by its rule (:mod:`.decision`) on the 95 % interval
    of a paired difference, in every seed set and (no harm) over the sets pooled."""
    tg = cfg.targets
    rule = rules(cfg)
    out: dict[str, Any] = {"targets": []}
    methods = {k[0] for k in rows.first}
    if not {PARTICLE, OPEN_LOOP} <= methods:
        return out
    with_truth = WITH_TRUE_STATE in methods
    sets = rows.sets
    span = (min(cfg.factors), max(cfg.factors))
    for f, g in product(cfg.factors, cfg.g_des):
        if f in tg.no_harm_factors:
            out["targets"] += [_no_harm_target(rows, rule, f, g, s) for s in rows.groups]
        elif f in span and with_truth:
            out["targets"] += [_learns_target(rows, rule, f, g, s) for s in sets]
    lo, hi = tg.coverage
    for s in sets:
        cov = np.concatenate([_covered(r) for f in cfg.factors for g in cfg.g_des for r in rows.get(PARTICLE, f, g, s)])
        out["targets"].append({"target": "coverage", "seed_set": s, "met": bool(lo <= cov.mean() <= hi),
                               "value": float(cov.mean()), "rule": "the share of steps covered in the range",
                               "text": f"the {cfg.interval:.0%} intervals cover the true g in {cov.mean():.1%} of the "
                                       f"steps over the grid (target {lo:.0%}–{hi:.0%})"})
    return out


def _no_harm_target(rows: _Rows, rule: dict[str, Rule], f, g, s) -> dict[str, Any]:
    """No harm at ``f``, ``g`` in seed set ``s`` (or pooled): particle non-inferior to open_loop."""
    d = rows.diff(PARTICLE, OPEN_LOOP, f, g, s)
    return _target("no_harm_pooled" if s == POOLED else "no_harm", s, f, g, decide(rule["no_harm"], d),
                   f"particle {d.reference + d.mean:.4f}, open_loop {d.reference:.4f} ({d.relative:+.2%}, "
                   f"{d.n} pairs): ")


def _learns_target(rows: _Rows, rule: dict[str, Rule], f, g, s) -> dict[str, Any]:
    """Learns at ``f``, ``g`` in seed set ``s``: particle superior to open_loop and
    non-inferior to E-MPC with the true state, both needed."""
    d_ol = rows.diff(PARTICLE, OPEN_LOOP, f, g, s)
    d_ts = rows.diff(PARTICLE, WITH_TRUE_STATE, f, g, s)
    share = (d_ts.reference + d_ts.mean) / d_ts.reference
    near = decide(rule["near_true_state"], d_ts)
    above = decide(rule["learns"], d_ol)
    return {**_target("learns", s, f, g, above, "against open_loop: "), "met": bool(near.met and above.met),
            "text": f"{share:.1%} of E-MPC with the true state; against true_state: "
                    f"{near.text()}; against open_loop: {above.text()}"}


_TARGET_TITLES = {
    "no_harm": "f = {nh}, every seed set: particle non-inferior to open_loop, margin {no_harm:.0%} of open_loop",
    "no_harm_pooled": "f = {nh}, the seed sets pooled: particle non-inferior to open_loop, margin {no_harm:.0%} of "
                      "open_loop",
    "learns": "f = {lo:g} and {hi:g}: particle non-inferior to E-MPC with the true state (margin {ts:.0%} of it) and "
              "superior to open_loop (margin 0)",
    "coverage": "the particle filter's intervals cover the true g in {clo:.0%}–{chi:.0%} of the steps",
}


def _report(cfg, n, command, elapsed, rows: _Rows, sess_rows, checks, methods) -> str:
    lines = (_report_intro(cfg, n, command, elapsed, rows.sets) + _report_design(cfg, n, checks)
             + _report_targets(cfg, checks) + _report_differences(cfg, rows) + _report_cells(cfg, rows, methods)
             + _report_sessions(cfg, sess_rows)
             + ["", "Files: " + ", ".join(f"`{name}`" for name in FILES) + "; `MANIFEST.json` is written last.", ""])
    return "\n".join(lines)


def _report_intro(cfg, n, command, elapsed, sets: list[int]) -> list[str]:
    """The report's title and what was run: seed sets, factors, estimators, sessions, tests."""
    return ["# E-MPC when the calibration is wrong", "",
            f"Produced by `{command}`: {len(sets)} seed set{'s' if len(sets) > 1 else ''} of {n} seeded rollouts per "
            f"cell ({', '.join(f'{s}–{s + n - 1}' for s in sets)}; within a set the same seeds, true g_0 and skill "
            f"outcomes for every method), tasks of T = {cfg.base.get('task', {}).get('steps', '?')} steps; factors "
            f"f = {', '.join(f'{f:g}' for f in cfg.factors)} (true lambda_g = f·calibrated, true K(q) = "
            f"clip(f·calibrated, 0, 1), true g_0 ~ U{tuple(cfg.base['responder']['options']['true_user']['g0_range'])}); "
            f"E-MPC with {', '.join(cfg.estimators)} ({TRUE_STATE}: the simulated user's true state, a reference, not "
            f"a bound: a method that plans differently can do better); {cfg.sessions} consecutive sessions per user "
            f"with the estimator's profile carried; {elapsed:.1f} s of rollouts. Means ± population std. Every "
            "comparison is paired by seed: Δ is the mean difference of per-rollout Satisfaction with its 95 % BCa "
            "bootstrap interval, p the two-sided Wilcoxon signed-rank test (scipy; zero differences ranked, Pratt). "
            "The tables are of each user's first session; P(calibration) is the particle filter's posterior weight of "
            "the hypothesis that the calibration holds, at the session's end.", ""]


def _report_design(cfg, n, checks) -> list[str]:
    """The seeds' role, the simulated person and the decision rules, up to the targets' heading."""
    tg = cfg.targets
    role = checks.get("seed_role", "evaluation")
    design = ", ".join(f"{s}–{s + n - 1}" for s in cfg.design_seeds) or "none named"
    spread = cfg.base["responder"]["options"]["true_user"].get("person_spread", 0.0)
    return [f"**Seeds.** This run's sets are **{role}** seeds: "
            + {"evaluation": "no design choice saw them, so its verdicts are evidence.",
               "design": "design choices were made on them, so its verdicts are no evidence of a claim.",
               "mixed": "some of them are design seeds, so its verdicts are no clean evidence."}[role]
            + f" Design seeds (the config's `design_seeds`): {design}.", "",
            f"**The simulated person.** " + (
                f"Each rollout is one person whose own factors on lambda_g and on every K(q) are drawn around the "
                f"calibration (times f): mean-one log-normal, log-sd {spread:g} per person (`person_spread`), the "
                "same person in every session and for every method; f = 1 is calibrated on average, not "
                "bit-identical." if spread else
                "Every person is exactly the calibration times f (`person_spread: 0`)."), "",
            "**Decision rules** (stated in the config before the data; the 95 % interval alone decides, the "
            f"Wilcoxon p is reported beside it at alpha = {tg.alpha}): "
            + "; ".join(f"{k}: {r.describe()}" for k, r in rules(cfg).items())
            + f" (the reference: open_loop for no_harm and learns, true_state for near_true_state; no_harm at "
              f"f = {', '.join(f'{f:g}' for f in tg.no_harm_factors)}, learns and near_true_state together at "
              f"f = {min(cfg.factors):g} and {max(cfg.factors):g}).", "", "## The targets", ""]


def _report_targets(cfg, checks) -> list[str]:
    """How many targets were met, then each kind's verdicts where it was checked."""
    tg = cfg.targets
    lines = []
    met = [t["met"] for t in checks.get("targets", [])]
    if met:
        lines += [f"{sum(met)} of {len(met)} met.", ""]
    for kind in ("no_harm", "no_harm_pooled", "learns", "coverage"):
        found = [t for t in checks.get("targets", []) if t["target"] == kind]
        if not found:
            continue
        lines += ["### " + _TARGET_TITLES[kind].format(no_harm=tg.no_harm, lo=min(cfg.factors), hi=max(cfg.factors),
                                                       ts=1 - tg.true_state_share, clo=tg.coverage[0],
                                                       chi=tg.coverage[1],
                                                       nh=", ".join(f"{f:g}" for f in tg.no_harm_factors)), ""]
        lines += [_target_line(kind, t) for t in found]
        lines.append("")
    return lines


def _target_line(kind: str, t: dict[str, Any]) -> str:
    where = _set_name(t["seed_set"]) + ("" if "factor" not in t else f", f = {t['factor']:g}, "
                                                                   f"g_des = {t['g_des']:g}")
    verdict = "" if kind.startswith("no_harm") else f" — {'met' if t['met'] else 'NOT met'}"  # (said in the text)
    return f"- {where}: {t['text']}{verdict}."


def _report_differences(cfg, rows: _Rows) -> list[str]:
    """The paired differences of first-session Satisfaction, per seed set and pooled."""
    lines = ["## Paired differences of Satisfaction (first session)", "",
             "Δ [95 % interval] (p) of each pair, per seed set" + (" and pooled" if len(rows.sets) > 1 else "") + ".", "",
             *tables.head(["f", "g_des", "method − reference", *(_set_name(s) for s in rows.groups)])]
    pairs = [(PARTICLE, OPEN_LOOP), (WITH_TRUE_STATE, OPEN_LOOP), (PARTICLE, WITH_TRUE_STATE)]
    for f, g, (m, ref) in product(cfg.factors, cfg.g_des, pairs):
        ds = [rows.diff(m, ref, f, g, s) for s in rows.groups]
        if any(d is None for d in ds):
            continue
        lines.append(tables.row([f"{f:g}", f"{g:g}", f"{m} − {ref}",
                                 *(f"{d.mean:+.3f} [{d.lo:+.3f}, {d.hi:+.3f}] ({d.p:.2g})" for d in ds)]))
    return lines


def _fmt(v, spec=".3f"):
    return "" if v is None or (isinstance(v, float) and np.isnan(v)) else format(v, spec)


def _report_cells(cfg, rows: _Rows, methods) -> list[str]:
    """Every cell's first-session metrics, the seed sets pooled."""
    lines = ["", "## Every cell (first session, the seed sets pooled)", "",
             *tables.head(["f", "g_des", "method", metric("satisfaction").short, "per seed set",
                           *(metric(m).short for m in ("engagement_acc", "workload_compliance", "skill_success")),
                           "g RMSE", "coverage", "P(calibration)"])]
    for f, g, m in product(cfg.factors, cfg.g_des, methods):
        rs = rows.get(m, f, g, rows.everything)
        sat = _sat(rs)
        rmse, cov = _errors(rs) if m.startswith("EMPC[") else (None, None)
        per = ", ".join(f"{_sat(rows.get(m, f, g, s)).mean():.3f}" for s in rows.sets)
        shares = [r["calibration_share"] for r in rs if r.get("calibration_share") is not None]
        lines.append(tables.row([f"{f:g}", f"{g:g}", m, f"{sat.mean():.3f} ± {sat.std():.3f}", per,
                                 f"{np.mean([r['engagement_acc'] for r in rs]):.3f}",
                                 f"{np.mean([r['workload_compliance'] for r in rs]):.3f}",
                                 f"{np.mean([r['skill_success'] for r in rs]):.3f}", _fmt(rmse), _fmt(cov, '.2f'),
                                 _fmt(float(np.mean(shares)) if shares else None, '.2f')]))
    return lines


def _report_sessions(cfg, sess_rows) -> list[str]:
    """Satisfaction and the estimate's error over the consecutive sessions."""
    lines = ["", "## Consecutive sessions (Satisfaction mean; g RMSE; the seed sets pooled)", "",
             *tables.head(["f", "g_des", "method", *(f"session {s}" for s in range(1, cfg.sessions + 1))])]
    by_cell: dict[tuple, list] = {}
    for f, g, m, s, mean, _sd, rmse, _cov in sess_rows:
        by_cell.setdefault((f, g, m), []).append(f"{mean:.3f}; {rmse:.3f}")
    for (f, g, m), cells in by_cell.items():
        lines.append(tables.row([f"{f:g}", f"{g:g}", m, *cells]))
    return lines


def _plot_satisfaction(ax, cfg, rows: _Rows, m: str, g) -> None:
    """Method ``m``'s mean Satisfaction over f at ``g``, the seed sets pooled, and (two or more
    sets) each set's mean, to show how much a set moves it."""
    means = [_sat(rows.get(m, f, g, rows.everything)).mean() for f in cfg.factors]
    (line,) = ax.plot(cfg.factors, means, marker="o", label=m)
    if len(rows.sets) < 2:
        return
    for s in rows.sets:
        ax.plot(cfg.factors, [_sat(rows.get(m, f, g, s)).mean() for f in cfg.factors], linestyle="none",
                marker=".", markersize=3, color=line.get_color(), alpha=0.5)


def _figure(path: Path, cfg, rows: _Rows, err_rows, sess_rows, methods, estimators) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(cfg.g_des) + 2, figsize=(4.2 * (len(cfg.g_des) + 2), 3.4))
    for ax, g in zip(axes, cfg.g_des):
        for m in methods:
            _plot_satisfaction(ax, cfg, rows, m, g)
        ax.set_xscale("log", base=2)
        ax.set_xticks(cfg.factors, [f"{f:g}" for f in cfg.factors])
        ax.set_title(f"Satisfaction, g_des = {g:g}")
        ax.set_xlabel("calibration factor f")
    axes[0].legend(fontsize=7)
    ax = axes[-2]
    for m in estimators:
        for f in (min(cfg.factors), max(cfg.factors)):
            pts = [(t, e) for ff, mm, t, e, _c in err_rows if ff == f and mm == m]
            ax.plot(*zip(*pts), label=f"{m}, f = {f:g}")
    ax.set_title("|estimate − true g| over the task")
    ax.set_xlabel("step t")
    ax.legend(fontsize=7)
    ax = axes[-1]
    for m in estimators:
        for f in (min(cfg.factors), max(cfg.factors)):
            pts = [(s, mean) for ff, g, mm, s, mean, *_ in sess_rows if ff == f and mm == m and g == cfg.g_des[0]]
            ax.plot(*zip(*pts), marker="o", label=f"{m}, f = {f:g}")
    ax.set_title(f"Satisfaction by session, g_des = {cfg.g_des[0]:g}")
    ax.set_xlabel("session")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
