"""The tables, the figure and the report of ``empc robustness`` (from its rollouts' rows)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import begin_outputs, finish_outputs, write_csv_atomic, write_text_atomic
from ..shards import ExecutionSettings
from .aggregate import mann_whitney
from .metrics import METRIC_NAMES
from .robustness import Cell, RobustnessConfig, load_robustness_config, robustness_cells, run_cells

__all__ = ["run_robustness", "FILES"]

FILES = ["robustness.csv", "robustness_rollouts.csv", "robustness_error.csv", "robustness_sessions.csv",
         "robustness.png", "report.md"]


def _gather(cells: list[Cell], results: list[list[dict]]) -> dict[tuple, list[dict]]:
    """Rows by ``(method, f, g_des)``, rollouts in seed order."""
    out: dict[tuple, list[dict]] = {}
    for cell, rows in zip(cells, results):
        out.setdefault((cell.method, cell.factor, cell.g_des), []).extend(rows)
    return out


def _errors(rows: list[dict]) -> tuple[float, float]:
    """RMSE of the estimate of ``g`` and the share of steps whose interval covers the true ``g``."""
    err = np.concatenate([r["estimate"] - r["truth"] for r in rows])
    cov = np.concatenate([(r["lo"] - 1e-9 <= r["truth"]) & (r["truth"] <= r["hi"] + 1e-9) for r in rows])
    if np.all(np.isnan(err)):
        return float("nan"), float("nan")
    return float(np.sqrt(np.nanmean(err**2))), float(np.mean(cov))


def run_robustness(out: Path, rollouts: int | None = None, config: str | Path | None = None,
                   settings: ExecutionSettings | None = None, progress: bool = True) -> dict[str, Any]:
    """Run the grid and write :data:`FILES`, then ``MANIFEST.json`` last; returns the checks."""
    cfg = load_robustness_config(config)
    n = rollouts or cfg.rollouts
    begin_outputs(out)
    settings = settings or ExecutionSettings()
    cells = robustness_cells(cfg, n)
    t0 = time.perf_counter()
    results = run_cells(cells, settings.executor, settings.workers, settings.scheduler, progress)
    elapsed = time.perf_counter() - t0
    by = _gather(cells, results)
    methods = list(dict.fromkeys(c.method for c in cells))
    first = {k: [r for r in v if r["session"] == 1] for k, v in by.items()}

    header = ["factor", "g_des", "method"] + [f"{m}_{s}" for m in METRIC_NAMES for s in ("mean", "std")] + [
        "g_rmse", "interval_coverage", "p_vs_open_loop", "p_vs_oracle"]
    rows = []
    for f in cfg.factors:
        for g in cfg.g_des:
            ref_ol = _sat(first.get(("EMPC[open_loop]", f, g)))
            ref_or = _sat(first.get(("EMPC[oracle]", f, g)))
            for m in methods:
                rs = first[(m, f, g)]
                metrics = [v for name in METRIC_NAMES for v in (float(np.mean([r[name] for r in rs])),
                                                                float(np.std([r[name] for r in rs])))]
                rmse, cov = _errors(rs) if m.startswith("EMPC[") else (None, None)
                sat = _sat(rs)
                p_ol = None if ref_ol is None or m == "EMPC[open_loop]" else mann_whitney(sat, ref_ol)
                p_or = None if ref_or is None or m == "EMPC[oracle]" else mann_whitney(sat, ref_or)
                rows.append([f, g, m, *metrics, rmse, cov, p_ol, p_or])
    # p-values keep three significant digits (the CSV writer's six decimals would round 1e-10 to 0)
    write_csv_atomic(out / "robustness.csv", header,
                     [r[:-2] + [None if p is None else f"{p:.3g}" for p in r[-2:]] for r in rows])

    write_csv_atomic(out / "robustness_rollouts.csv",
                     ["factor", "g_des", "method", "rollout", "session", *METRIC_NAMES, "g_rmse", "interval_coverage"],
                     [[f, g, m, r["rollout"], r["session"], *[float(r[k]) for k in METRIC_NAMES], *_errors([r])]
                      for (m, f, g), rs in by.items() for r in rs])

    estimators = [m for m in methods if m.startswith("EMPC[")]
    err_rows = []
    for f in cfg.factors:
        for m in estimators:
            rs = [r for g in cfg.g_des for r in first[(m, f, g)]]
            err = np.stack([r["estimate"] - r["truth"] for r in rs])
            cov = np.stack([(r["lo"] - 1e-9 <= r["truth"]) & (r["truth"] <= r["hi"] + 1e-9) for r in rs])
            for t in range(err.shape[1]):
                err_rows.append([f, m, t + 1, float(np.mean(np.abs(err[:, t]))), float(np.mean(cov[:, t]))])
    write_csv_atomic(out / "robustness_error.csv", ["factor", "method", "t", "g_abs_error_mean", "interval_coverage"],
                     err_rows)

    sess_rows = []
    for f in cfg.factors:
        for g in cfg.g_des:
            for m in estimators:
                for s in range(1, cfg.sessions + 1):
                    rs = [r for r in by[(m, f, g)] if r["session"] == s]
                    rmse, cov = _errors(rs)
                    sess_rows.append([f, g, m, s, float(np.mean(_sat(rs))), float(np.std(_sat(rs))), rmse, cov])
    write_csv_atomic(out / "robustness_sessions.csv",
                     ["factor", "g_des", "method", "session", "satisfaction_mean", "satisfaction_std", "g_rmse",
                      "interval_coverage"], sess_rows)

    _figure(out / "robustness.png", cfg, header, rows, err_rows, sess_rows, methods, estimators)
    checks = _checks(cfg, first)
    command = (f"empc robustness --out {out} --rollouts {n}" + (f" --config {config}" if config else "")
               + f" --executor {settings.executor} --workers {settings.workers}")
    write_text_atomic(out / "report.md", _report(cfg, n, command, elapsed, header, rows, sess_rows, checks, methods))
    finish_outputs(out, command, FILES)
    return checks


def _sat(rows: list[dict] | None) -> np.ndarray | None:
    return None if rows is None else np.array([r["satisfaction"] for r in rows])


def _checks(cfg: RobustnessConfig, first: dict) -> dict[str, Any]:
    """The robustness targets, each met or not with its margin."""
    tg = cfg.targets
    out: dict[str, Any] = {"cells": []}
    have = {"EMPC[particle]", "EMPC[open_loop]", "EMPC[oracle]"} <= {k[0] for k in first}
    if not have:
        return out
    for f in cfg.factors:
        for g in cfg.g_des:
            pf, ol, orc = (_sat(first[(m, f, g)]) for m in ("EMPC[particle]", "EMPC[open_loop]", "EMPC[oracle]"))
            p = mann_whitney(pf, ol)
            cell = {"factor": f, "g_des": g, "particle": float(pf.mean()), "open_loop": float(ol.mean()),
                    "oracle": float(orc.mean()), "p_vs_open_loop": p}
            if f == 1.0:
                rel = (pf.mean() - ol.mean()) / ol.mean()
                cell["check"] = f"within {tg.no_harm:.0%} of open_loop"
                cell["value"] = f"{rel:+.1%}"
                cell["met"] = bool(abs(rel) <= tg.no_harm)
            elif f in (min(cfg.factors), max(cfg.factors)):
                share = pf.mean() / orc.mean()
                beats = bool(pf.mean() > ol.mean() and p < tg.alpha)
                cell["check"] = f">= {tg.oracle_share:.0%} of oracle and beats open_loop (p < {tg.alpha})"
                cell["value"] = f"{share:.1%} of oracle; {pf.mean() - ol.mean():+.3f} vs open_loop, p = {p:.2g}"
                cell["met"] = bool(share >= tg.oracle_share and beats)
            out["cells"].append(cell)
    cov = np.concatenate([np.concatenate([(r["lo"] - 1e-9 <= r["truth"]) & (r["truth"] <= r["hi"] + 1e-9)
                                          for r in first[("EMPC[particle]", f, g)]])
                          for f in cfg.factors for g in cfg.g_des])
    lo, hi = tg.coverage
    out["coverage"] = {"value": float(cov.mean()), "target": [lo, hi], "met": bool(lo <= cov.mean() <= hi)}
    return out


def _report(cfg, n, command, elapsed, header, rows, sess_rows, checks, methods) -> str:
    col = {h: i for i, h in enumerate(header)}
    lines = ["# E-MPC when the calibration is wrong", "",
             f"Produced by `{command}`: {n} seeded rollouts per cell (the same seeds, true g_0 and skill outcomes "
             f"for every method), tasks of T = {cfg.base.get('task', {}).get('steps', '?')} steps; factors f = "
             f"{', '.join(f'{f:g}' for f in cfg.factors)} (true lambda_g = f·calibrated, true K(q) = clip(f·calibrated, "
             f"0, 1), true g_0 ~ U{tuple(cfg.base['responder']['options']['true_user']['g0_range'])}); E-MPC with "
             f"{', '.join(cfg.estimators)}; {cfg.sessions} consecutive sessions per user with the estimator's profile "
             f"carried; {elapsed:.1f} s of rollouts. Means ± population std; p-values: two-sided Mann-Whitney U on "
             "per-rollout Satisfaction (scipy). The tables are of each user's first session.", "",
             "## The targets", ""]
    for c in checks.get("cells", []):
        if "check" in c:
            lines.append(f"- f = {c['factor']:g}, g_des = {c['g_des']:g}: particle {c['particle']:.3f}, open_loop "
                         f"{c['open_loop']:.3f}, oracle {c['oracle']:.3f} — {c['check']}: {c['value']} — "
                         f"{'met' if c['met'] else 'NOT met'}.")
    if "coverage" in checks:
        cv = checks["coverage"]
        lines.append(f"- The particle filter's {cfg.interval:.0%} intervals cover the true g in {cv['value']:.1%} of the "
                     f"steps over the grid (target {cv['target'][0]:.0%}–{cv['target'][1]:.0%}) — "
                     f"{'met' if cv['met'] else 'NOT met'}.")
    lines += ["", "## Every cell (first session)", "",
              "| f | g_des | method | Satisfaction | Eng. acc. | Compliance | Skill success | g RMSE | coverage | "
              "p vs open_loop | p vs oracle |", "|---|---|---|---|---|---|---|---|---|---|---|"]

    def fmt(v, spec=".3f"):
        return "" if v is None or (isinstance(v, float) and np.isnan(v)) else format(v, spec)

    for r in rows:
        lines.append(f"| {r[0]:g} | {r[1]:g} | {r[2]} | {r[col['satisfaction_mean']]:.3f} ± "
                     f"{r[col['satisfaction_std']]:.3f} | {r[col['engagement_acc_mean']]:.3f} | "
                     f"{r[col['workload_compliance_mean']]:.3f} | {r[col['skill_success_mean']]:.3f} | "
                     f"{fmt(r[col['g_rmse']])} | {fmt(r[col['interval_coverage']], '.2f')} | "
                     f"{fmt(r[col['p_vs_open_loop']], '.2g')} | {fmt(r[col['p_vs_oracle']], '.2g')} |")
    lines += ["", "## Consecutive sessions (Satisfaction mean; g RMSE)", "",
              "| f | g_des | method | " + " | ".join(f"session {s}" for s in range(1, cfg.sessions + 1)) + " |",
              "|---|---|---|" + "---|" * cfg.sessions]
    table: dict[tuple, list] = {}
    for f, g, m, s, mean, _sd, rmse, _cov in sess_rows:
        table.setdefault((f, g, m), []).append(f"{mean:.3f}; {rmse:.3f}")
    for (f, g, m), cells in table.items():
        lines.append(f"| {f:g} | {g:g} | {m} | " + " | ".join(cells) + " |")
    lines += ["", "Files: " + ", ".join(f"`{name}`" for name in FILES) + "; `MANIFEST.json` is written last.", ""]
    return "\n".join(lines)


def _figure(path: Path, cfg, header, rows, err_rows, sess_rows, methods, estimators) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    col = {h: i for i, h in enumerate(header)}
    fig, axes = plt.subplots(1, len(cfg.g_des) + 2, figsize=(4.2 * (len(cfg.g_des) + 2), 3.4))
    for ax, g in zip(axes, cfg.g_des):
        for m in methods:
            pts = [(r[0], r[col["satisfaction_mean"]]) for r in rows if r[1] == g and r[2] == m]
            ax.plot(*zip(*pts), marker="o", label=m)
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
