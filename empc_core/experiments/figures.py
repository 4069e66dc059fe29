"""The simulation study's figures (matplotlib, Agg), drawn from the same rows as the CSVs."""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import NullFormatter  # noqa: E402

from ..atomic import write_bytes_atomic  # noqa: E402
from ..metrics import metric  # noqa: E402
from .aggregate import TABLE1_METRICS  # noqa: E402

__all__ = ["draw_all"]

def _save(fig, path: Path) -> None:
    # (every figure lays itself out, its legend inside it: no "tight" bounding box, which costs a
    # third draw of every figure)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    write_bytes_atomic(path, buf.getvalue())


def _reciprocal(value: float) -> str:
    """``1/240`` for 0.0041666…, else the value with three significant digits."""
    n = 1.0 / value if value else 0.0
    return f"1/{round(n)}" if n >= 2 and abs(n - round(n)) < 1e-6 * n else f"{value:.3g}"


def _col(header, name):
    return header.index(name)


def _legend_below(fig, handles, labels, ncol: int, title: str | None = None) -> None:
    """The legend in a band at the foot of ``fig``, and the axes laid out above it."""
    rows = -(-len(labels) // ncol) + (1 if title else 0)
    band = (0.15 + 0.22 * rows) / fig.get_figheight()  # inches of legend, as a fraction of the height
    fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=8, title=title, bbox_to_anchor=(0.5, 0.0),
               frameon=True)
    fig.tight_layout(rect=(0.0, band, 1.0, 1.0))


def _lines(header, rows, x, facet, metrics, series="method", xlog=False, title=""):
    facets = sorted({r[_col(header, facet)] for r in rows}) if facet else [None]
    names = list(dict.fromkeys(r[_col(header, series)] for r in rows))
    ncol = min(5, len(names))
    width = max(3.6 * len(facets), 1.45 * ncol + 0.3)  # wide enough for the legend's columns
    fig, axes = plt.subplots(len(metrics), len(facets), figsize=(width, 2.6 * len(metrics)),
                             squeeze=False, sharex=True, sharey=True)
    for j, f in enumerate(facets):
        sub = [r for r in rows if facet is None or r[_col(header, facet)] == f]
        for i, m in enumerate(metrics):
            ax = axes[i][j]
            for s in names:
                pts = sorted((r[_col(header, x)], r[_col(header, m + "_mean")]) for r in sub if r[_col(header, series)] == s)
                ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o", ms=3, label=str(s))
            if xlog:  # ticks at the swept values, as 1/n when they are (λ_g = 1/240 .. 1/15)
                ax.set_xscale("log")
                ax.xaxis.set_minor_formatter(NullFormatter())
                values = sorted({r[_col(header, x)] for r in sub})
                ax.set_xticks(values, [_reciprocal(v) for v in values], fontsize=8)
            ax.set_ylim(-0.02, 1.02)
            ax.grid(alpha=0.3)
            if j == 0:
                ax.set_ylabel(metric(m).short)
            if i == 0 and facet:
                ax.set_title(f"{facet} = {f}")
            if i == len(metrics) - 1:
                ax.set_xlabel(x)
    handles, labels = axes[0][0].get_legend_handles_labels()
    if title:
        fig.suptitle(title)
    _legend_below(fig, handles, labels, ncol, None if series == "method" else series)
    return fig


def _bars(header, rows, ref, alpha, title):
    g_values = sorted({r[0] for r in rows})
    names = list(dict.fromkeys(r[1] for r in rows))
    width = 0.8 / len(names)
    fig, ax = plt.subplots(figsize=(6, 3.2))
    for k, m in enumerate(names):
        sub = [next(r for r in rows if r[0] == g and r[1] == m) for g in g_values]
        xs = [i + (k - (len(names) - 1) / 2) * width for i in range(len(g_values))]
        ax.bar(xs, [r[2] for r in sub], width, yerr=[r[3] for r in sub], capsize=3, label=m)
        for xv, r in zip(xs, sub):
            if r[4] is not None and r[4] < alpha:
                ax.text(xv, min(1.0, r[2] + r[3]) + 0.02, "*", ha="center")
    ax.set_xticks(range(len(g_values)), [f"g_des = {g}" for g in g_values])
    ax.set_ylim(0, 1.1)
    ax.set_ylabel(metric("satisfaction").label)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(title + f"  (* p < {alpha} vs {ref}, Mann-Whitney U)", fontsize=9)
    fig.tight_layout()
    return fig


def _table1(cfg, header, rows):
    paper = {(c.g_des, c.method): c for c in cfg.paper_table1}
    metrics = TABLE1_METRICS
    g_values = sorted({r[0] for r in rows})
    names = list(dict.fromkeys(r[1] for r in rows))
    fig, axes = plt.subplots(1, 3, figsize=(15, 3.8), sharey=True)
    width = 0.8 / len(names)
    for ax, m in zip(axes, metrics):
        for k, name in enumerate(names):
            sub = [next(r for r in rows if r[0] == g and r[1] == name) for g in g_values]
            xs = [i + (k - (len(names) - 1) / 2) * width for i in range(len(g_values))]
            ax.bar(xs, [r[_col(header, m + "_mean")] for r in sub], width, label=name)
            for xv, g in zip(xs, g_values):
                if (g, name) in paper:
                    ax.plot(xv, getattr(paper[(g, name)], m), "k_", ms=8, mew=2)
        ax.set_xticks(range(len(g_values)), [f"g_des = {g}" for g in g_values])
        ax.set_title(metric(m).label + " (black: the paper)")
        ax.set_ylim(0, 1.05)
    handles, labels = axes[0].get_legend_handles_labels()
    _legend_below(fig, handles, labels, 5)
    return fig


def draw_all(cfg, tabs, out: Path) -> None:
    """One PNG per table or figure of the simulation study."""
    h, r = tabs["table1"]
    _save(_table1(cfg, h, r), out / "table1.png")
    metrics = ["engagement_acc", "skill_success", "satisfaction"]
    h, r = tabs["fig3a"]
    _save(_lines(h, r, "p_success", "g_des", metrics, title="Fig. 3a (averaged over tau_w)"), out / "fig3a.png")
    h, r = tabs["fig3b"]
    _save(_lines(h, r, "tau_w", None, metrics, title=f"Fig. 3b (g_des = {cfg.fig3b.g_des}, averaged over p_success)"),
          out / "fig3b.png")
    for fig in ("fig4a", "fig4b"):
        h, r = tabs[fig]
        _save(_bars(h, r, getattr(cfg, fig)[0], cfg.significance_level, f"Fig. {fig[3:]}"), out / f"{fig}.png")
    h, r = tabs["figA1"]
    _save(_lines(h, r, "tau_w", "g_des", ["engagement_acc", "satisfaction"], title="A1: across tau_w"), out / "figA1.png")
    h, r = tabs["figA2"]
    _save(_lines(h, r, "impact_hard", None, ["engagement_acc", "satisfaction"], series="g_des",
                 title="A2: query impact K (easy = K/2)"), out / "figA2.png")
    h, r = tabs["figA3"]
    _save(_lines(h, r, "lambda_g", None, ["engagement_acc", "satisfaction"], series="g_des", xlog=True,
                 title="A3: lambda_g [1/s]"), out / "figA3.png")
