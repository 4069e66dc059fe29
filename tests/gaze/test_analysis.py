"""The gaze analysis: frames on the log's steps, the two tables, the χ² test; recomputed by hand
from the per-frame CSV of a simulated study."""

from __future__ import annotations

import csv
import json
import math
import statistics
from pathlib import Path

import numpy as np
import pytest

from empc_core.errors import ConfigError
from empc_core.gaze.analysis import CATEGORIES, chi2_test, hit_table, label_frames, step_spans
from empc_core.gaze.frames import Frames
from empc_core.gaze.targets import Calibration, Target

HERE = Path(__file__).parent


def _events():
    return [{"event": "session_start", "logged_at": 100.0},
            {"event": "step_end", "t": 0, "logged_at": 110.0, "engagement": 0.5, "g_des": 0.6, "queries": ["a"],
             "success": True},
            {"event": "step_end", "t": 1, "logged_at": 120.0, "engagement": 0.2, "g_des": 0.6, "queries": [],
             "success": False},
            {"event": "session_start", "logged_at": 200.0},  # resumed after a crash
            {"event": "step_end", "t": 2, "logged_at": 210.0, "engagement": 0.95, "g_des": 0.6, "queries": [],
             "success": True}]


CAL = Calibration((Target("robot", -40.0, -30.0, 10.0), Target("plate", 0.0, -45.0, 8.0),
                   Target("tablet", 30.0, -30.0, 8.0)))


def test_frames_take_the_step_whose_span_holds_their_time():
    spans = step_spans(_events())
    assert [(s.t, s.start, s.end) for s in spans] == [(0, 100.0, 110.0), (1, 110.0, 120.0), (2, 200.0, 210.0)]
    nan = math.nan
    rows = [[99.0, 1, -30, -40, 0, 0], [105.0, 1, -30, -41, 0, 0], [110.0, 1, -45, 1, 0, 0],
            [110.5, 0, nan, nan, nan, nan], [150.0, 1, -30, 30, 0, 0], [205.0, 1, 20, 0, 0, 0],
            [211.0, 1, -30, 30, 0, 0]]
    labels = label_frames(Frames.from_rows(rows), spans, CAL, threshold=0.3)
    assert labels["step"].tolist() == [-1, 0, 0, 1, -1, 2, -1]
    assert labels["group"].tolist() == ["outside", "close", "close", "deviated", "outside", "deviated", "outside"]
    assert labels["hit"].tolist() == ["robot", "robot", "plate", "no_face", "tablet", "no_hit", "tablet"]
    assert labels["deviation"][1] == pytest.approx(0.1) and labels["deviation"][3] == pytest.approx(0.4)
    # the threshold is inclusive: |0.5 - 0.6| = 0.1 is close at 0.1, deviated below
    assert label_frames(Frames.from_rows(rows), spans, CAL, threshold=0.1)["group"][1] == "close"
    assert label_frames(Frames.from_rows(rows), spans, CAL, threshold=0.09)["group"][1] == "deviated"


def test_chi2_by_hand():
    group = np.array(["close"] * 10 + ["deviated"] * 10, dtype=object)
    hit = np.array(["robot"] * 6 + ["plate"] * 3 + ["no_hit"] * 1 + ["robot"] * 7 + ["no_hit"] * 3, dtype=object)
    table = hit_table(group, hit)
    assert table["close"]["rates"] == {"robot": 60.0, "plate": 30.0, "tablet": 0.0, "no_hit": 10.0}
    res = chi2_test(table)
    assert res["left_out"] == ["tablet"] and res["dof"] == 2
    obs = np.array([[6, 3, 1], [7, 0, 3]])
    exp = obs.sum(1)[:, None] * obs.sum(0)[None, :] / obs.sum()
    stat = float(((obs - exp) ** 2 / exp).sum())
    from scipy.stats import chi2

    assert res["chi2"] == pytest.approx(stat) and res["p"] == pytest.approx(chi2.sf(stat, 2))


@pytest.fixture(scope="module")
def simulated_study(tmp_path_factory):
    from empc_core.study.runs import run_simulated
    from empc_core.study.schema import load_study

    out = tmp_path_factory.mktemp("gaze_study")
    study = load_study(HERE / "gaze_study.yaml")
    run_simulated(study, HERE / "gaze_study.yaml", out, 4)
    return out


@pytest.mark.slow
def test_simulated_study_folder_has_consent_calibration_and_frames(simulated_study):
    sub = simulated_study / "sim-001"
    consent = json.loads((sub / "consent.json").read_text())
    assert consent["camera"] is True and consent["video"] is True and len(consent["asked"]) == 2
    cal = [json.loads(line) for line in (sub / "gaze_calibration.jsonl").read_text().splitlines()]
    assert len(cal) == 1 and set(cal[0]["targets"]) == {"robot", "plate", "tablet"}
    assert (sub / "gaze_calibration.png").stat().st_size > 1000
    order = json.loads((sub / "participant.json").read_text())["order"]
    for k, c in enumerate(order, 1):
        assert (sub / f"gaze-{k}-{c}.csv").exists()
        assert not (sub / f"video-{k}-{c}.avi").exists()  # a simulated participant has no video


@pytest.mark.slow
def test_the_tables_recomputed_by_hand_from_the_per_frame_csv(simulated_study, tmp_path):
    from empc_core.gaze.report import gaze_report

    out = tmp_path / "report"
    summary = gaze_report(simulated_study, out)
    with open(out / "gaze_frames.csv", newline="") as fh:
        frames = list(csv.DictReader(fh))
    assert len(frames) == summary["frames"] > 0
    # every frame's g_t and g_des are those of the step whose span on the log's clock holds it
    run = [json.loads(x) for x in (simulated_study / "sim-001" / f"run-1-{frames[0]['condition']}.jsonl")
           .read_text().splitlines()]
    ends = [e for e in run if e["event"] == "step_end"]
    first = [f for f in frames if f["participant"] == "sim-001" and f["position"] == "1"]
    for f in first:
        step = next(e for e in ends if e["t"] == int(f["step"]))
        assert float(f["g_t"]) == pytest.approx(step["engagement"], abs=1e-6)
        assert float(f["time"]) <= step["logged_at"]
        assert f["group"] == ("close" if abs(step["engagement"] - step["g_des"]) <= 0.3 else "deviated")
    with open(out / "gaze_hits.csv", newline="") as fh:
        hits = {(r["scope"], r["group"], r["category"]): r for r in csv.DictReader(fh)}
    with open(out / "gaze_head_pose.csv", newline="") as fh:
        poses = {(r["scope"], r["group"], r["angle"]): r for r in csv.DictReader(fh)}
    with open(out / "gaze_chi2.csv", newline="") as fh:
        chi = {r["scope"]: r for r in csv.DictReader(fh)}
    counts = {}
    for g in ("close", "deviated"):
        mine = [f for f in frames if f["group"] == g and f["hit"] != "no_face"]
        for c in CATEGORIES:
            n = sum(f["hit"] == c for f in mine)
            counts[g, c] = n
            assert int(hits["pooled", g, c]["frames"]) == n
            assert float(hits["pooled", g, c]["rate_percent"]) == pytest.approx(100 * n / len(mine), abs=1e-5)
        for angle in ("pitch", "yaw", "roll"):
            v = [float(f[angle]) for f in mine]
            assert float(poses["pooled", g, angle]["mean_deg"]) == pytest.approx(statistics.fmean(v), abs=1e-5)
            assert float(poses["pooled", g, angle]["std_deg"]) == pytest.approx(statistics.stdev(v), abs=1e-5)
    assert float(hits["pooled", "close", "robot"]["paper_rate_percent"]) == 64.43
    assert float(poses["pooled", "deviated", "yaw"]["paper_std_deg"]) == 41.17
    obs = np.array([[counts[g, c] for c in CATEGORIES] for g in ("close", "deviated")])
    exp = obs.sum(1)[:, None] * obs.sum(0)[None, :] / obs.sum()
    assert float(chi["pooled"]["chi2"]) == pytest.approx(float(((obs - exp) ** 2 / exp).sum()), rel=1e-5)
    assert int(chi["pooled"]["dof"]) == 3
    assert set(chi) == {"pooled", "sim-001", "sim-002", "sim-003", "sim-004"}
    md = (out / "gaze.md").read_text()
    assert "| robot |" in md and "64.43 / 73.35" in md and "χ² =" in md
    manifest = json.loads((out / "MANIFEST.json").read_text())
    assert "gaze_frames.csv" in manifest["files"] and "fig_gaze.png" in manifest["files"]


@pytest.mark.slow
def test_study_analyze_includes_gaze_and_a_lost_face_is_reported(simulated_study, tmp_path):
    from empc_core.gaze.frames import read_frames_csv, write_frames_csv
    from empc_core.gaze.report import gaze_report
    from empc_core.study.analysis import analyze

    summary = analyze(simulated_study, tmp_path / "a", intervals=False)
    assert "gaze" in summary and (tmp_path / "a" / "gaze.md").exists()
    assert "## Gaze" in (tmp_path / "a" / "report.md").read_text()
    # a copy of the folder where sim-002 lost the face for the second half of a run
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(simulated_study, copy)
    path = next((copy / "sim-002").glob("gaze-1-*.csv"))
    f = read_frames_csv(path)
    rows = [[t, int(face), p, y, r, e] for t, face, p, y, r, e in
            zip(f.time, f.face, f.pitch, f.yaw, f.roll, f.reprojection_px)]
    half = len(rows) // 2
    for row in rows[half:]:
        row[1:] = [0, math.nan, math.nan, math.nan, math.nan]
    path.unlink()
    write_frames_csv(path, rows)
    gap = float(f.time[-1] - f.time[half])
    out = gaze_report(copy, tmp_path / "b", max_gap_s=0.9 * gap)
    lost = [p for p in out["problems"] if p[3] == "face_lost"]
    assert [p[:2] for p in lost] == [["sim-002", 1]] and f"no face for {gap:.1f} s" in lost[0][4]


def test_a_folder_without_head_poses_is_refused(tmp_path):
    from empc_core.gaze.report import gaze_report
    from empc_core.study.runs import run_simulated
    from empc_core.study.schema import load_study

    study_file = HERE.parent / "study" / "short_study.yaml"
    run_simulated(load_study(study_file), study_file, tmp_path / "s", 1)
    with pytest.raises(ConfigError, match="no participant has per-frame head poses"):
        gaze_report(tmp_path / "s", tmp_path / "r")


@pytest.mark.slow
def test_a_participant_who_declined_the_camera_is_never_analysed(simulated_study, tmp_path):
    import shutil

    from empc_core.gaze.report import gaze_report

    folder = tmp_path / "study"
    shutil.copytree(simulated_study, folder)
    consent = folder / "sim-002" / "consent.json"
    data = json.loads(consent.read_text())
    consent.write_text(json.dumps({**data, "camera": False}))  # head poses there, yet the person said no
    (folder / "sim-003" / "gaze_calibration.jsonl").write_text('{"event": "gaze_calibration", "targ')  # cut
    out = tmp_path / "report"
    gaze_report(folder, out)
    with open(out / "gaze_frames.csv", newline="") as fh:
        people = {r["participant"] for r in csv.DictReader(fh)}
    assert "sim-002" not in people and {"sim-001", "sim-003"} <= people
    text = (out / "gaze_problems.csv").read_text()
    assert f"{consent}: the participant did not consent to the camera; their head poses are not analysed" in text
    assert "gaze_calibration.jsonl: holds no complete calibration (cut or damaged?)" in text


def test_a_frames_file_that_is_not_utf8_is_refused_naming_its_line(tmp_path):
    from empc_core.errors import ConfigError
    from empc_core.gaze.frames import read_frames_csv, write_frames_csv

    path = tmp_path / "gaze-1-EMPC.csv"
    write_frames_csv(path, [[1.0, 1, 0.1, 0.2, 0.3, 0.5], [2.0, 1, 0.1, 0.2, 0.3, 0.5]])
    assert len(read_frames_csv(path)) == 2
    with open(path, "ab") as fh:
        fh.write(b"3.0,1,\xff\xfe,0,0,0\n")
    with pytest.raises(ConfigError, match=rf"^{path}: line 4: not UTF-8 text \(byte \d+\); the file was changed"):
        read_frames_csv(path)
