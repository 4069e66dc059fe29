"""``report.md``: the simulation study's tables, the tuned values, the significance tests, our Table I
beside the paper's, and each of the paper's claims checked against our numbers."""

from __future__ import annotations

import platform
from pathlib import Path

import numpy as np

from .. import tables
from ..atomic import write_text_atomic
from ..metrics import metric
from .aggregate import METRIC_COLUMNS, TABLE1_METRICS, StudyResults

__all__ = ["claims", "write_report"]


def _f(v, nd=3):
    return "" if v is None else (f"{v:.{nd}f}" if isinstance(v, float) else str(v))


def _md_table(header, rows, nd=3):
    return "\n".join(tables.table(header, ([_f(v, nd) for v in r] for r in rows)))


def _p(v):
    return "" if v is None else (f"{v:.2e}" if v < 1e-3 else f"{v:.3f}")


def claims(cfg, res: StudyResults, tabs) -> list[tuple[str, bool, str]]:
    """The paper's claims (``paper-notes`` §6), each as (claim, holds, evidence)."""
    out = []
    alpha = cfg.significance_level
    g_values = cfg.grid.g_des
    methods = list(cfg.methods)
    if "EMPC" not in methods:  # every claim is about E-MPC: a study without it makes none
        return out
    for g in g_values if len(methods) > 1 else ():
        means = {m: float(res.satisfaction(m, g).mean()) for m in methods}
        other = max((m for m in methods if m != "EMPC"), key=means.get)
        tied = abs(means[other] - means["EMPC"]) <= 1e-12
        out.append((f"E-MPC has the highest Satisfaction of all methods at g_des = {g} (whole grid)",
                    means["EMPC"] >= means[other] - 1e-12,
                    f"EMPC {means['EMPC']:.3f}; best other {other} {means[other]:.3f}"
                    + (" (tied: identical decisions here)" if tied else "")))
    h, rows = tabs["table1"]
    cell = {(r[0], r[1]): dict(zip(h, r)) for r in rows}
    g_hi = max(g_values)
    if "NoWorkloadCst" in methods:
        comp = cell[(g_hi, "NoWorkloadCst")]["workload_compliance_mean"]
        out.append((f"NoWorkloadCst exceeds tau_w about half the time at g_des = {g_hi} (Table I cell)",
                    abs(comp - 0.5) <= cfg.table1_tolerance, f"compliance {comp:.3f}"))
    ablations = {"NoWorkloadCst", "NoEngagementTrack"} <= set(methods)
    for g in g_values if ablations else ():  # the claim compares E-MPC with both ablations
        acc = {m: cell[(g, m)]["engagement_acc_mean"] for m in ("EMPC", "NoWorkloadCst", "NoEngagementTrack")}
        out.append((f"NoEngagementTrack tracks engagement worst of E-MPC and its two ablations at g_des = {g}",
                    min(acc, key=acc.get) == "NoEngagementTrack",
                    ", ".join(f"{k} {v:.3f}" for k, v in acc.items())))
    for fig, label in (("fig4a", "engagement-only queries raise Satisfaction"), ("fig4b", "E-MPC beats")):
        h, rows = tabs[fig]
        for r in rows:
            if r[4] is None:
                continue
            ref = next(x for x in rows if x[0] == r[0] and x[4] is None)
            holds = ref[2] > r[2] and r[4] < alpha
            what = (f"{label} significantly (EMPC vs {r[1]}) at g_des = {r[0]}" if fig == "fig4a"
                    else f"{label} {r[1]} significantly at g_des = {r[0]}")
            out.append((what, holds, f"EMPC {ref[2]:.3f} vs {r[2]:.3f}, p = {_p(r[4])}"))
    return out


def write_report(cfg, res: StudyResults, tabs, out: Path, rollouts: int, elapsed_s: float, settings,
                 config_path: str) -> None:
    parts = [
        "# E-MPC simulation study",
        "",
        f"Produced by `empc reproduce --out {out} --rollouts {rollouts} {settings.describe()}` from "
        f"`{config_path}`: {rollouts} seeded rollouts per condition, the same seeds for every method; "
        f"{len(cfg.grid.g_des) * len(cfg.grid.p_success) * len(cfg.grid.tau_w)} conditions "
        f"(g_des × p_success × tau_w), {len(cfg.methods)} methods, the tuning grid and the appendix sweeps "
        f"ran in {elapsed_s:.1f} s (Python {platform.python_version()}, {settings.summary()}; shards resumed from "
        "an earlier run are not in this time). "
        "Means ± population std over rollouts; compliance is a fraction.",
        "",
        "## The paper's claims",
        "",
    ]
    rows = [(c, "yes" if ok else "**no**", ev) for c, ok, ev in claims(cfg, res, tabs)]
    parts += [_md_table(["claim", "holds", "evidence"], rows), ""]

    paper = {(c.g_des, c.method): c for c in cfg.paper_table1}
    h, t1 = tabs["table1"]
    side = []
    misses = []
    for r in t1:
        row = dict(zip(h, r))
        pc = paper.get((row["g_des"], row["method"]))
        if pc is None:
            continue
        cells = []
        for m in TABLE1_METRICS:
            ours, theirs = row[m + "_mean"], getattr(pc, m)
            ok = abs(ours - theirs) <= cfg.table1_tolerance
            if not ok:
                misses.append(f"{row['method']} at g_des = {row['g_des']}: {m} {ours:.3f} vs {theirs:.3f}")
            cells += [f"{ours:.3f} ± {row[m + '_std']:.3f}", f"{theirs:.3f}", f"{ours - theirs:+.3f}" + ("" if ok else " ✗")]
        side.append([row["g_des"], row["method"], *cells])
    parts += [
        f"## Table I beside the paper's (p_success = {cfg.table1.p_success}, tau_w = {cfg.table1.tau_w})",
        "",
        f"Δ = ours − paper; ✗ marks a cell outside ±{cfg.table1_tolerance}.",
        "",
        _md_table(["g_des", "method", *(h for m in TABLE1_METRICS for h in (f"{metric(m).short} (ours)", "paper", "Δ"))],
                  side),
        "",
        ("Every cell lies within the tolerance." if not misses else
         "Cells outside the tolerance:\n\n" + "\n".join(f"- {m}" for m in misses)),
        "",
        "## Table I, every method",
        "",
        _md_table(h, t1),
        "",
    ]
    for fig, title in (("fig4a", "Fig. 4a: engagement-only queries"), ("fig4b", "Fig. 4b: heuristic baselines")):
        h, r = tabs[fig]
        parts += [f"## {title} (Satisfaction over the whole grid; Mann-Whitney U, two-sided)", "",
                  _md_table(h, [[*x[:4], _p(x[4])] for x in r]), ""]
    h, r = tabs["fig3a"]
    parts += ["## Satisfaction by persona over the whole grid", ""]
    methods = list(cfg.methods)
    parts += [_md_table(["method", *[f"g_des = {g}" for g in cfg.grid.g_des]],
                        [[m, *[f"{res.satisfaction(m, g).mean():.3f} ± {res.satisfaction(m, g).std():.3f}"
                               for g in cfg.grid.g_des]] for m in methods]), ""]
    h, r = tabs["tuning"]
    if r:
        parts += ["## Tuned options, per condition", "",
                  "Chosen from the config's grid to maximise mean Satisfaction (ties: the value listed first).", ""]
        by_method: dict[str, list] = {}
        for x in r:
            by_method.setdefault(x[0], []).append(x)
        for m, xs in by_method.items():
            opt = xs[0][1]
            g_values, w_values = cfg.grid.g_des, cfg.grid.tau_w
            table = []
            for g in g_values:
                for p in cfg.grid.p_success:
                    table.append([g, p, *[next(x[5] for x in xs if x[2] == g and x[3] == p and x[4] == w) for w in w_values]])
            parts += [f"{m}: `{opt}` (rows g_des, p_success; columns tau_w)", "",
                      _md_table(["g_des", "p_success", *[f"tau_w = {w}" for w in w_values]], table, nd=2), ""]
    parts += [
        "## Files",
        "",
        "Each table is a CSV and a PNG in this directory: `table1`, `fig3a` (averaged over tau_w), `fig3b` "
        f"(g_des = {cfg.fig3b.g_des}, averaged over p_success), `fig4a`, `fig4b`, `figA1` (across tau_w and "
        "personas), `figA2` (query impact), `figA3` (lambda_g); `tuning.csv` lists every tuned value.",
        "",
    ]
    write_text_atomic(out / "report.md", "\n".join(parts))


def claims_summary(report: Path) -> str:
    """One line on the claims' verdict in ``report`` (a ``report.md``): how many hold, which do not."""
    text = Path(report).read_text(encoding="utf-8")
    section = text.split("## The paper's claims", 1)[-1].split("\n## ", 1)[0]
    rows = [line.strip("| ").split(" | ") for line in section.splitlines()
            if line.startswith("| ") and not line.startswith("| claim |")]
    failed = [cells[0] for cells in rows if len(cells) > 1 and cells[1].strip("*") != "yes"]
    summary = f"the paper's claims: {len(rows) - len(failed)} of {len(rows)} hold"
    return summary + ("" if not failed else "; do not hold: " + "; ".join(failed))
