"""Writes the simulation study's CSVs (the contract tools read), figures and ``report.md``."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import begin_outputs, finish_outputs, write_csv_atomic
from .aggregate import METRIC_COLUMNS, StudyResults, mann_whitney, metric_row

__all__ = ["tables", "write_outputs"]


def tables(cfg, res: StudyResults) -> dict[str, tuple[list[str], list[list]]]:
    """Every CSV of the simulation study as ``name -> (header, rows)``."""
    g_values, p_values, w_values = cfg.grid.g_des, cfg.grid.p_success, cfg.grid.tau_w
    methods = list(cfg.methods)
    out: dict[str, tuple[list[str], list[list]]] = {}

    c = cfg.table1
    out["table1"] = (["g_des", "method", *METRIC_COLUMNS], [
        [g, m, *metric_row(res.pooled(m, g, c.p_success, c.tau_w))] for g in g_values for m in methods])
    out["fig3a"] = (["g_des", "p_success", "method", *METRIC_COLUMNS], [
        [g, p, m, *metric_row(res.pooled(m, g, p))] for g in g_values for p in p_values for m in methods])
    out["fig3b"] = (["tau_w", "method", *METRIC_COLUMNS], [
        [w, m, *metric_row(res.pooled(m, cfg.fig3b.g_des, tau_w=w))] for w in w_values for m in methods])
    for fig in ("fig4a", "fig4b"):
        names = getattr(cfg, fig)
        ref = names[0]
        rows = []
        for g in g_values:
            base = res.satisfaction(ref, g)
            for m in names:
                s = res.satisfaction(m, g)
                rows.append([g, m, float(s.mean()), float(s.std()), None if m == ref else mann_whitney(base, s)])
        out[fig] = (["g_des", "method", "satisfaction_mean", "satisfaction_std", f"p_value_vs_{ref}"], rows)
    out["figA1"] = (["g_des", "tau_w", "method", *METRIC_COLUMNS], [
        [g, w, m, *metric_row(res.pooled(m, g, tau_w=w))] for g in g_values for w in w_values for m in methods])
    qi = cfg.appendix.query_impact
    out["figA2"] = ([f"g_des", "impact_hard", "impact_easy", *METRIC_COLUMNS], [
        [g, k, k / 2, *metric_row(res.pooled(k, g, table=res.impact))] for g in g_values for k in qi.values])
    out["figA3"] = (["g_des", "lambda_g", *METRIC_COLUMNS], [
        [g, lam, *metric_row(res.pooled(lam, g, table=res.lambda_g))]
        for g in g_values for lam in cfg.appendix.lambda_g.values])
    tuned = [m for m, spec in cfg.methods.items() if spec.tune is not None]
    out["tuning"] = (["method", "option", "g_des", "p_success", "tau_w", "value", "satisfaction_mean"], [
        [m, cfg.methods[m].tune.option, g, p, w, res.chosen[(m, g, p, w)],
         float(res.satisfaction(m, g, p, w).mean())]
        for m in tuned for g in g_values for p in p_values for w in w_values])
    return out


def write_outputs(cfg, raw: dict[tuple, np.ndarray], out: Path, rollouts: int, elapsed_s: float,
                  settings, config_path: str) -> dict[str, Any]:
    """Resolve tuning, then write ``<name>.csv`` and ``<name>.png`` for every table and figure,
    and ``report.md`` (which says how it ran: ``settings``, an
    :class:`~empc_core.shards.ExecutionSettings`). Returns the tables."""
    from .figures import draw_all
    from .report import write_report

    tuned = {m: spec.tune.values for m, spec in cfg.methods.items() if spec.tune is not None}
    res = StudyResults.from_jobs(raw, tuned)
    tabs = tables(cfg, res)
    begin_outputs(out)
    started = time.time() - 1.0  # mtime resolution
    for name, (header, rows) in tabs.items():
        write_csv_atomic(out / f"{name}.csv", header, rows)
    draw_all(cfg, tabs, out)
    write_report(cfg, res, tabs, out, rollouts=rollouts, elapsed_s=elapsed_s, settings=settings,
                 config_path=config_path)
    written = [p.name for p in out.iterdir() if p.is_file() and not p.name.startswith(".")
               and p.suffix in (".csv", ".png", ".md") and p.stat().st_mtime >= started]
    finish_outputs(out, f"empc reproduce --config {config_path} --rollouts {rollouts}", written)
    return tabs
