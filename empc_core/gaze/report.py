"""``empc study gaze``: the paper's gaze tables per participant and pooled, from the study
folder's per-frame head poses (``gaze-K-CONDITION.csv``), calibrations
(``gaze_calibration.jsonl``) and session logs (``run-K-CONDITION.jsonl``).

Writes, in the report folder:

* ``gaze_frames.csv`` — one row per frame (:data:`.analysis.FRAME_COLUMNS`): every table below
  is computed from it alone (:func:`tables_from_frames`);
* ``gaze_hits.csv`` — per scope (``pooled`` or a participant) × group × category: frames and
  rate [%], the paper's rate beside the pooled one;
* ``gaze_head_pose.csv`` — per scope × group × angle: n, mean, std [deg], the paper's beside;
* ``gaze_chi2.csv`` — per scope: χ², dof, p, n;
* ``gaze_steps.csv`` — per participant × run × step: frames, hits, share on a task target,
  ``g_t``, ``g_des``, ``|g_t − g_des|``, group, the queries asked and the step's success;
* ``gaze_problems.csv`` — what was missing or suspect (a run without frames, no calibration,
  a face lost for longer than ``max_gap_s``, frames outside the run);
* ``fig_gaze.png``, ``gaze.md``, and ``MANIFEST.json`` last.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from .. import tables
from ..atomic import begin_outputs, finish_outputs, write_csv_atomic, write_text_atomic
from ..errors import ConfigError
from .analysis import (CATEGORIES, FRAME_COLUMNS, GROUPS, PAPER_HEAD_POSE, PAPER_HITS, chi2_test, head_pose_table,
                       hit_table, label_frames, step_spans, step_table)
from .frames import read_frames_csv
from .targets import CALIBRATION_FILE, load_calibration

__all__ = ["frames_file", "gaze_present", "tables_from_frames", "gaze_report", "GAZE_FILES"]

GAZE_FILES = ["gaze_frames.csv", "gaze_hits.csv", "gaze_head_pose.csv", "gaze_chi2.csv", "gaze_steps.csv",
              "gaze_problems.csv", "fig_gaze.png", "gaze.md"]


def frames_file(k: int, condition: str) -> str:
    """The per-frame head poses of the ``k``-th run (beside ``run-K-CONDITION.jsonl``)."""
    return f"gaze-{k}-{condition}.csv"


def gaze_present(root: Path, people: list[Any]) -> bool:
    """Whether any participant of the folder has per-frame head poses."""
    return any((root / p.pid / frames_file(k, c)).exists() for p in people for k, c in enumerate(p.info["order"], 1))


def tables_from_frames(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The hit table, head-pose table and χ² test of the per-frame rows (dicts keyed by
    :data:`FRAME_COLUMNS`, as read back from ``gaze_frames.csv``)."""
    group = np.array([r["group"] for r in rows], dtype=object)
    hit = np.array([r["hit"] for r in rows], dtype=object)

    def num(name: str) -> np.ndarray:
        return np.array([float(r[name]) if r[name] not in ("", None) else math.nan for r in rows])

    hits = hit_table(group, hit)
    return {"hits": hits, "head_pose": head_pose_table(group, num("pitch"), num("yaw"), num("roll")),
            "chi2": chi2_test(hits), "outside": int(np.sum(group == "outside"))}


def _fmt(x: Any, digits: int = 2) -> str:
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{digits}f}"


def gaze_report(folder: str | Path, out: str | Path, study_path: str | Path | None = None, threshold: float = 0.3,
                max_gap_s: float = 10.0, allow_incomplete: bool = False, write_manifest: bool = True,
                command: str | None = None) -> dict[str, Any]:
    """Write the gaze report of the study folder ``folder`` to ``out``; the pooled tables and
    counts as a dict. ``threshold``: |g_t − g_des| above it is *deviated* (the paper: 0.3)."""
    if not 0.0 <= threshold <= 1.0:
        raise ConfigError(f"--threshold {threshold}: give |g_t - g_des| between 0 and 1 (the paper: 0.3)")
    root = Path(folder)
    study, people = _participants_with_gaze(root, study_path, allow_incomplete)
    out_dir = begin_outputs(out)
    frame_rows: list[dict[str, Any]] = []
    step_rows: list[list[Any]] = []
    problems: list[list[Any]] = []
    for p in people:
        frames, steps, found = _participant_rows(root, p, threshold, max_gap_s)
        frame_rows += frames
        step_rows += steps
        problems += found
    written = _write_frames(out_dir, frame_rows)
    by_scope = _tables_by_scope(written, people)
    _write_tables(out_dir, by_scope, step_rows, problems)
    from .figures import gaze_figure

    pooled = by_scope["pooled"]
    gaze_figure(out_dir / "fig_gaze.png", {g: {c: pooled["hits"][g]["rates"][c] or 0.0 for c in CATEGORIES}
                                           for g in GROUPS}, CATEGORIES,
                [(r[10] if r[10] is not None else 0.0, r[13]) for r in step_rows])
    write_text_atomic(out_dir / "gaze.md", _markdown(study.name, by_scope, threshold, problems, len(people)))
    if write_manifest:
        finish_outputs(out_dir, command or f"empc study gaze {folder} --out {out} --threshold {threshold:g}", GAZE_FILES)
    return {"participants": len(people), "frames": len(written), "pooled": pooled, "problems": problems}


def _participants_with_gaze(root: Path, study_path: str | Path | None, allow_incomplete: bool) -> tuple[Any, list[Any]]:
    """The study and the participants the enrolment register's audit clears
    (:func:`..study.analysis.analyze` checks the same); :class:`ConfigError` when none has
    per-frame head poses."""
    from ..study.analysis import _problems_text, _study_for, load_responses
    from ..study.register import audit

    if not root.is_dir():
        raise ConfigError(f"{root}: not a folder; give the --out folder of `empc study run`")
    _, study, digest = _study_for(root, study_path)
    found = audit(root, study, digest)
    if found.problems and not allow_incomplete:
        raise ConfigError(_problems_text(found))
    people = load_responses(root, found)
    if not gaze_present(root, people):
        raise ConfigError(f"{root}: no participant has per-frame head poses (gaze-K-CONDITION.csv); record the camera "
                          "(gaze: in the study file), attach a video (empc study attach-video), or run --simulated "
                          "with gaze: in the study file")
    return study, people


def _participant_rows(root: Path, p: Any, threshold: float,
                      max_gap_s: float) -> tuple[list[dict[str, Any]], list[list[Any]], list[list[Any]]]:
    """One participant's frame rows, step rows and problems, run by run."""
    sub = root / p.pid
    frame_rows: list[dict[str, Any]] = []
    step_rows: list[list[Any]] = []
    problems: list[list[Any]] = []
    declined = _declined_camera(sub)
    if declined:  # (head poses of a person who said no to the camera are never analysed)
        return frame_rows, step_rows, [[p.pid, "", "", "no_consent", declined]]
    calibration = load_calibration(sub / CALIBRATION_FILE)
    if calibration is None:
        cal = sub / CALIBRATION_FILE
        found = "holds no complete calibration (cut or damaged?)" if cal.exists() and cal.stat().st_size else \
            "no gaze calibration"
        problems.append([p.pid, "", "", "no_calibration", f"{cal}: {found}; every frame with a face counts as no "
                         "hit"])
    for k, condition in enumerate(p.info["order"], 1):
        path = sub / frames_file(k, condition)
        if not path.exists():
            problems.append([p.pid, k, condition, "no_frames", f"{path}: not there (no camera, declined, or not "
                             "attached); this run is not in the gaze tables"])
            continue
        frames, steps, found = _run_rows(p, k, condition, path, calibration, threshold, max_gap_s)
        frame_rows += frames
        step_rows += steps
        problems += found
    return frame_rows, step_rows, problems


def _declined_camera(sub: Path) -> str:
    """Why the participant's head poses in ``sub`` must not be analysed (``""``: they may): their
    ``consent.json`` (written when the study asked, ``gaze:`` in the study file) says no to the
    camera, or cannot be read. Without that file (a study that did not ask) nothing is refused."""
    path = sub / "consent.json"
    if not path.exists():
        return ""
    try:
        consent = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        return f"{path}: not readable ({exc}); without the participant's consent their head poses are not analysed"
    if not isinstance(consent, dict) or consent.get("camera") is not True:
        return (f"{path}: the participant did not consent to the camera; their head poses are not analysed (files of "
                "them should not exist: check how they came there)")
    return ""


def _run_rows(p: Any, k: int, condition: str, path: Path, calibration: Any, threshold: float,
              max_gap_s: float) -> tuple[list[dict[str, Any]], list[list[Any]], list[list[Any]]]:
    """The ``k``-th run's frames, each put on the step of the session log at its time and
    labelled; its steps; and its problems (a face lost too long, frames outside the run)."""
    frames = read_frames_csv(path)
    spans = step_spans(p.runs.get(condition, []))
    labels = label_frames(frames, spans, calibration, threshold)
    problems = []
    gap = frames.longest_gap_s()
    if gap > max_gap_s:
        problems.append([p.pid, k, condition, "face_lost", f"{path}: no face for {gap:.1f} s at a stretch "
                         f"(more than {max_gap_s:g} s); those frames are counted as no face"])
    outside = int(np.sum(labels["group"] == "outside"))
    if outside:
        problems.append([p.pid, k, condition, "outside_run", f"{path}: {outside} of {len(frames)} frames lie "
                         "outside every step of the run's log; not analysed"])
    frame_rows = []
    for i in range(len(frames)):
        face = bool(frames.face[i])
        frame_rows.append({"participant": p.pid, "position": k, "condition": condition,
                           "time": float(frames.time[i]), "step": int(labels["step"][i]),
                           "g_t": labels["g_t"][i], "g_des": labels["g_des"][i],
                           "deviation": labels["deviation"][i], "group": labels["group"][i], "face": int(face),
                           "pitch": frames.pitch[i] if face else None, "yaw": frames.yaw[i] if face else None,
                           "roll": frames.roll[i] if face else None, "hit": labels["hit"][i]})
    step_rows = [[p.pid, k, condition, r["step"], r["frames"], r["face"]] + [r[c] for c in CATEGORIES]
                 + [r["on_target"], r["g_t"], r["g_des"], r["deviation"],
                    "close" if r["deviation"] <= threshold + 1e-12 else "deviated", r["queries"], r["success"]]
                 for r in step_table(labels, spans)]
    return frame_rows, step_rows, problems


def _cell(v: Any) -> Any:
    return None if isinstance(v, float) and not math.isfinite(v) else v


def _write_frames(out_dir: Path, frame_rows: list[dict[str, Any]]) -> list[dict[str, str]]:
    """``gaze_frames.csv``, and its rows as read back: every table is computed from the file as
    written, so that file alone reproduces them."""
    write_csv_atomic(out_dir / "gaze_frames.csv", FRAME_COLUMNS,
                     [[_cell(r[c]) for c in FRAME_COLUMNS] for r in frame_rows])
    with open(out_dir / "gaze_frames.csv", newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _tables_by_scope(written: list[dict[str, str]], people: list[Any]) -> dict[str, dict[str, Any]]:
    """The tables pooled, then of each participant with frames."""
    scopes = {"pooled": written}
    for p in people:
        mine = [r for r in written if r["participant"] == p.pid]
        if mine:
            scopes[p.pid] = mine
    return {scope: tables_from_frames(rows) for scope, rows in scopes.items()}


def _write_tables(out_dir: Path, by_scope: dict[str, dict[str, Any]], step_rows: list[list[Any]],
                  problems: list[list[Any]]) -> None:
    """``gaze_hits.csv``, ``gaze_head_pose.csv``, ``gaze_chi2.csv``, ``gaze_steps.csv`` and
    ``gaze_problems.csv``."""
    hits_rows, pose_rows, chi_rows = [], [], []
    for scope, t in by_scope.items():
        hits, pose = _scope_rows(scope, t)
        hits_rows += hits
        pose_rows += pose
        c2 = t["chi2"]
        chi_rows.append([scope, c2["chi2"], c2["dof"], c2["p"], c2["n"], "+".join(c2["left_out"]), c2["why"]])
    write_csv_atomic(out_dir / "gaze_hits.csv", ["scope", "group", "category", "frames", "rate_percent",
                                                 "paper_rate_percent"], hits_rows)
    write_csv_atomic(out_dir / "gaze_head_pose.csv", ["scope", "group", "angle", "n", "mean_deg", "std_deg",
                                                      "paper_mean_deg", "paper_std_deg"], pose_rows)
    write_csv_atomic(out_dir / "gaze_chi2.csv", ["scope", "chi2", "dof", "p", "n", "categories_left_out", "why"],
                     chi_rows)
    write_csv_atomic(out_dir / "gaze_steps.csv", ["participant", "position", "condition", "step", "frames", "face",
                                                  *CATEGORIES, "on_target_share", "g_t", "g_des", "deviation", "group",
                                                  "queries", "success"], step_rows)
    write_csv_atomic(out_dir / "gaze_problems.csv", ["participant", "position", "condition", "problem", "what"],
                     problems)


def _scope_rows(scope: str, t: dict[str, Any]) -> tuple[list[list[Any]], list[list[Any]]]:
    """One scope's rows of the hit table and of the head-pose table, the paper's beside the pooled."""
    hits_rows, pose_rows = [], []
    for g in GROUPS:
        for c in CATEGORIES:
            paper = PAPER_HITS[c][GROUPS.index(g)] if scope == "pooled" else None
            hits_rows.append([scope, g, c, t["hits"][g]["counts"][c], t["hits"][g]["rates"][c], paper])
        hits_rows.append([scope, g, "no_face", t["hits"][g]["no_face"], None, None])
        for angle in ("pitch", "yaw", "roll"):
            mean, std = t["head_pose"][g][angle]
            paper = PAPER_HEAD_POSE[angle][GROUPS.index(g)] if scope == "pooled" else (None, None)
            pose_rows.append([scope, g, angle, t["head_pose"][g]["n"], mean, std, paper[0], paper[1]])
    return hits_rows, pose_rows


def _markdown(name: str, by_scope: dict[str, Any], threshold: float, problems: list, people: int) -> str:
    pooled = by_scope["pooled"]
    h = pooled["hits"]
    lines = [f"# Gaze: {name}", "",
             f"{people} participants; frames put on the step of the session log at their time; close: "
             f"|g_t - g_des| <= {threshold:g}, deviated: above (the paper: 0.3). Rates over the frames with a face.", "",
             "## Gaze hit rates (pooled)", "",
             *tables.table(["category", "close (%)", "deviated (%)", "paper: close / deviated (%)"],
                           ([c.replace("_", " "), _fmt(h["close"]["rates"][c]), _fmt(h["deviated"]["rates"][c]),
                             f"{PAPER_HITS[c][0]:.2f} / {PAPER_HITS[c][1]:.2f}"] for c in CATEGORIES))]
    lines.append(f"| frames with a face (no face) | {h['close']['frames']} ({h['close']['no_face']}) | "
                 f"{h['deviated']['frames']} ({h['deviated']['no_face']}) | |")
    c2 = pooled["chi2"]
    lines += ["", (f"χ² = {_fmt(c2['chi2'])}, dof = {c2['dof']}, p = {c2['p']:.3g}, n = {c2['n']} frames"
                   if c2["p"] is not None else f"χ² test not possible: {c2['why']}")
              + (f" (left out, no frame hit them: {', '.join(c2['left_out'])})" if c2["left_out"] else "")
              + "; the paper: p < 0.001.", "",
              "## Head pose (pooled; deg)", "",
              *tables.head(["angle", "close mean", "close std", "deviated mean", "deviated std",
                            "paper: close mean / std, deviated mean / std"])]
    hp = pooled["head_pose"]
    for angle in ("pitch", "yaw", "roll"):
        (pc, sc), (pd, sd) = PAPER_HEAD_POSE[angle]
        lines.append(tables.row([angle, _fmt(hp["close"][angle][0]), _fmt(hp["close"][angle][1]),
                                 _fmt(hp["deviated"][angle][0]), _fmt(hp["deviated"][angle][1]),
                                 f"{pc:.2f} / {sc:.2f}, {pd:.2f} / {sd:.2f}"]))
    lines += ["", "The angles are relative to the camera (docs/study.md, Gaze); the paper's camera stood elsewhere, so "
              "its means are not comparable to a lab's, only the difference between the groups.", "",
              "## Per participant", "",
              *tables.head(["participant", "frames close / deviated", "robot close / dev. (%)", "plate", "tablet",
                            "no hit", "χ² p"])]
    for scope, t in by_scope.items():
        if scope == "pooled":
            continue
        hh = t["hits"]
        p = t["chi2"]["p"]
        lines.append(tables.row([scope, f"{hh['close']['frames']} / {hh['deviated']['frames']}",
                                 *(f"{_fmt(hh['close']['rates'][c], 1)} / {_fmt(hh['deviated']['rates'][c], 1)}"
                                   for c in CATEGORIES),
                                 "n/a" if p is None else f"{p:.3g}"]))
    lines += ["", "## Problems", ""]
    lines += [f"- {r[0]}{f' run {r[1]} ({r[2]})' if r[1] else ''}: {r[3]}: {r[4]}" for r in problems] or ["None."]
    lines += ["", "Files: gaze_frames.csv (per frame; every table is computed from it), gaze_hits.csv, "
              "gaze_head_pose.csv, gaze_chi2.csv, gaze_steps.csv (per step, with the step's queries), "
              "gaze_problems.csv, fig_gaze.png.", ""]
    return "\n".join(lines)
