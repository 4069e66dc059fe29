"""Figures of the gaze analysis (matplotlib, written atomically as PNG)."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ..atomic import write_bytes_atomic
from .targets import Calibration

__all__ = ["calibration_figure", "gaze_figure"]

_COLOURS = {"robot": "tab:blue", "plate": "tab:orange", "tablet": "tab:green", "no_hit": "tab:gray"}


def _save(fig: Any, path: Path) -> None:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    write_bytes_atomic(path, buf.getvalue())


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def calibration_figure(path: str | Path, calibration: Calibration,
                       samples: Mapping[str, Sequence[tuple[float, float]]] | None = None) -> None:
    """Each target's calibration frames (yaw, pitch) and its direction and angular radius
    (drawn as a circle in yaw–pitch: exact near the centre of the view, approximate far off it)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.2, 4.2), dpi=110)
    for t in calibration.targets:
        colour = _COLOURS.get(t.name, None)
        pts = np.asarray(list((samples or {}).get(t.name, [])), dtype=float).reshape(-1, 2)
        if len(pts):
            ax.scatter(pts[:, 0], pts[:, 1], s=6, alpha=0.5, color=colour)
        ax.add_patch(plt.Circle((t.yaw, t.pitch), t.radius_deg, fill=False, color=colour, lw=1.5))
        ax.plot([t.yaw], [t.pitch], "+", color=colour, ms=10)
        ax.annotate(f"{t.name} (r = {t.radius_deg:.1f}°, {t.frames} frames)", (t.yaw, t.pitch + t.radius_deg),
                    ha="center", va="bottom", fontsize=8, color=colour)
    ax.set_xlabel("yaw (deg)")
    ax.set_ylabel("pitch (deg)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.margins(0.2)
    ax.set_title("gaze calibration: a frame hits the nearest target within its circle", fontsize=9)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    _save(fig, Path(path))


def gaze_figure(path: str | Path, rates: Mapping[str, Mapping[str, float]], categories: Sequence[str],
                per_step: Sequence[Sequence[Any]] | None = None) -> None:
    """Left: hit rates [%] per category, close vs deviated (the paper's Table); right: the
    share of frames on a task target per step, with the step's |g_t − g_des|."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2 if per_step else 1, figsize=(9.5 if per_step else 5, 3.6), dpi=110, squeeze=False)
    ax = axes[0][0]
    groups = list(rates)
    width = 0.8 / max(1, len(groups))
    for j, g in enumerate(groups):
        ax.bar(np.arange(len(categories)) + (j - (len(groups) - 1) / 2) * width,
               [rates[g].get(c, 0.0) for c in categories], width, label=g)
    ax.set_xticks(np.arange(len(categories)), [c.replace("_", " ") for c in categories])
    ax.set_ylabel("frames (%)")
    ax.legend(fontsize=8)
    ax.set_title("gaze hit rates", fontsize=9)
    if per_step:
        ax2 = axes[0][1]
        x = np.arange(len(per_step))
        on_target = [r[0] for r in per_step]
        dev = [r[1] for r in per_step]
        ax2.plot(x, on_target, "o-", ms=3, label="frames on a task target")
        ax2.plot(x, dev, "s--", ms=3, label="|g_t - g_des|")
        ax2.set_xlabel("step (all runs, in order)")
        ax2.set_ylim(0, 1.05)
        ax2.legend(fontsize=8)
        ax2.set_title("per step", fontsize=9)
    fig.tight_layout()
    _save(fig, Path(path))
