"""The paper's gaze analysis (its appendix, "Eye-gaze Analysis"): hit rates on the task's
targets and head-pose statistics when the engagement ``g_t`` is close to ``g_des`` vs when it
deviates from it, and the χ² test between the two.

Every frame of a run is put on the step of the session log whose time span holds it (from the
previous ``step_end``, or the ``session_start``, to its own ``step_end``, both by ``logged_at``);
the step's ``engagement`` and ``g_des`` (as logged at its end) give ``|g_t − g_des|``, *close*
when ``≤ threshold`` (0.3, the paper's), else *deviated*. A frame outside every step (before the
run, after it, while it was stopped for a crash) is counted as ``outside`` and not analysed.
Hits are the calibration's (:mod:`.targets`); rates are over the frames with a face (as the
paper's, whose four rates add up to 100 %), and frames without one are counted beside them.

The χ² test is scipy's ``chi2_contingency`` on the 2 × 4 table of frame counts (close, deviated ×
robot, plate, tablet, no hit), without Yates' correction (it applies to 2 × 2 only); a target no
frame hit in either group is left out of the test (its expected count is 0) and named.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from .frames import Frames
from .targets import NO_FACE, NO_HIT, TASK_TARGETS, Calibration
from ..events import SESSION_START, STEP_END

__all__ = ["CATEGORIES", "GROUPS", "PAPER_HITS", "PAPER_HEAD_POSE", "FRAME_COLUMNS", "StepSpan", "step_spans",
           "label_frames", "hit_table", "head_pose_table", "chi2_test", "step_table"]

CATEGORIES = (*TASK_TARGETS, NO_HIT)
GROUPS = ("close", "deviated")

# The paper's Table (appendix): hit rates [%] close to g_des / deviated.
PAPER_HITS = {"robot": (64.43, 73.35), "plate": (11.51, 4.33), "tablet": (9.27, 4.14), "no_hit": (14.79, 18.18)}
# The paper's Table (appendix): head pose [deg], (mean, std) close / deviated.
PAPER_HEAD_POSE = {"pitch": ((-38.28, 28.06), (-30.57, 27.68)), "yaw": ((-58.17, 21.71), (-53.25, 41.17)),
                   "roll": ((41.18, 30.39), (32.60, 32.50))}

FRAME_COLUMNS = ["participant", "position", "condition", "time", "step", "g_t", "g_des", "deviation", "group",
                 "face", "pitch", "yaw", "roll", "hit"]
"""The columns of the per-frame table ``gaze_frames.csv`` that every table is computed from."""


@dataclass(frozen=True)
class StepSpan:
    """One step of a run: its index ``t``, its time span [``start``, ``end``] on the log's
    clock [s], ``g_t`` and ``g_des`` at its end, and the queries asked during it."""

    t: int
    start: float
    end: float
    g_t: float
    g_des: float
    queries: tuple[str, ...]
    success: bool


def step_spans(events: Sequence[dict[str, Any]]) -> list[StepSpan]:
    """The steps of a run's session log, in order (a resumed run: each resumption starts at its
    own ``session_start``)."""
    spans, start = [], None
    for e in events:
        kind = e.get("event")
        if kind == SESSION_START.name:
            start = float(e["logged_at"])
        elif kind == STEP_END.name and start is not None:
            end = float(e["logged_at"])
            spans.append(StepSpan(int(e["t"]), start, end, float(e["engagement"]), float(e["g_des"]),
                                  tuple(e.get("queries") or ()), bool(e.get("success"))))
            start = end
    return spans


def label_frames(frames: Frames, spans: Sequence[StepSpan], calibration: Calibration | None,
                 threshold: float = 0.3) -> dict[str, np.ndarray]:
    """Per frame (each shape (N,)): ``step`` (−1 outside every step), ``g_t``, ``g_des``,
    ``deviation`` = |g_t − g_des|, ``group`` (``close``, ``deviated`` or ``outside``) and
    ``hit`` (a target, ``no_hit``, or ``no_face``)."""
    n = len(frames)
    step = np.full(n, -1)
    g_t = np.full(n, np.nan)
    g_des = np.full(n, np.nan)
    if spans:
        ends = np.array([s.end for s in spans])
        starts = np.array([s.start for s in spans])
        k = np.searchsorted(ends, frames.time, side="left")
        inside = k < len(spans)
        kk = np.where(inside, k, 0)
        inside &= frames.time >= starts[kk]
        step[inside] = np.array([s.t for s in spans])[kk[inside]]
        g_t[inside] = np.array([s.g_t for s in spans])[kk[inside]]
        g_des[inside] = np.array([s.g_des for s in spans])[kk[inside]]
    deviation = np.abs(g_t - g_des)
    group = np.where(step < 0, "outside", np.where(deviation <= threshold + 1e-12, "close", "deviated")).astype(object)
    if calibration is None:
        hit = np.where(frames.face, NO_HIT, NO_FACE).astype(object)
    else:
        hit = calibration.classify(frames.yaw, frames.pitch)
    return {"step": step, "g_t": g_t, "g_des": g_des, "deviation": deviation, "group": group, "hit": hit}


def hit_table(group: np.ndarray, hit: np.ndarray) -> dict[str, dict[str, Any]]:
    """Per group: frame counts per category, ``frames`` with a face, ``no_face``, and
    ``rates`` [%] per category over the frames with a face (None when there are none)."""
    out = {}
    for g in GROUPS:
        mine = hit[group == g]
        counts = {c: int(np.sum(mine == c)) for c in CATEGORIES}
        face = sum(counts.values())
        out[g] = {"counts": counts, "frames": face, "no_face": int(np.sum(mine == NO_FACE)),
                  "rates": {c: (100.0 * counts[c] / face if face else None) for c in CATEGORIES}}
    return out


def head_pose_table(group: np.ndarray, pitch: np.ndarray, yaw: np.ndarray, roll: np.ndarray) -> dict[str, dict]:
    """Per group and angle: (mean, std with ddof = 1) [deg] over the frames with a face, and n."""
    out: dict[str, dict] = {}
    for g in GROUPS:
        sel = (group == g) & np.isfinite(yaw)
        n = int(sel.sum())
        out[g] = {"n": n}
        for name, values in (("pitch", pitch), ("yaw", yaw), ("roll", roll)):
            v = values[sel]
            out[g][name] = (float(v.mean()) if n else None, float(v.std(ddof=1)) if n > 1 else None)
    return out


def chi2_test(table: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """χ² test of independence of group × category (scipy), on the categories some frame hit."""
    from scipy.stats import chi2_contingency

    used = [c for c in CATEGORIES if any(table[g]["counts"][c] for g in GROUPS)]
    left = [c for c in CATEGORIES if c not in used]
    counts = np.array([[table[g]["counts"][c] for c in used] for g in GROUPS])
    if len(used) < 2 or (counts.sum(axis=1) == 0).any():
        return {"chi2": None, "dof": None, "p": None, "n": int(counts.sum()), "categories": used, "left_out": left,
                "why": "needs frames in both groups and in two categories or more"}
    res = chi2_contingency(counts, correction=False)
    return {"chi2": float(res.statistic), "dof": int(res.dof), "p": float(res.pvalue), "n": int(counts.sum()),
            "categories": used, "left_out": left, "why": ""}


def step_table(labels: dict[str, np.ndarray], spans: Sequence[StepSpan]) -> list[dict[str, Any]]:
    """Per step: its frames, frames with a face, hits per category, the share of face frames on
    a task target, ``|g_t − g_des|``, its group, and the queries asked and success (the session's
    events of that step)."""
    rows = []
    for s in spans:
        sel = labels["step"] == s.t
        hits = labels["hit"][sel]
        face = int(np.sum(hits != NO_FACE))
        counts = {c: int(np.sum(hits == c)) for c in CATEGORIES}
        on_target = sum(counts[c] for c in TASK_TARGETS)
        dev = abs(s.g_t - s.g_des)
        rows.append({"step": s.t, "start": s.start, "end": s.end, "frames": int(sel.sum()), "face": face, **counts,
                     "on_target": (on_target / face) if face else None, "g_t": s.g_t, "g_des": s.g_des,
                     "deviation": dev, "queries": "+".join(s.queries), "success": s.success})
    return rows
