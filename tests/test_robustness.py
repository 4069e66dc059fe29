"""``empc robustness`` on a tiny grid: its files, MANIFEST.json last, the same CSVs on any executor."""

from __future__ import annotations

import csv
import json

import pytest
import yaml

from empc_core.cli import main
from empc_core.errors import ConfigError
from empc_core.experiments.robustness import load_robustness_config

TINY = {
    "base": {"domain": {"name": "feeding", "options": {"p_success": 0.8}}, "task": {"steps": 4},
             "user": {"tau_w": 0.5, "impacts": {"draw_points": 1.0, "shape_mcq": 0.5}},
             "responder": {"name": "simulated_user", "options": {"signals": {"report_every": 2},
                                                                 "true_user": {"g0_range": [0.0, 0.4]}}},
             "estimator": {"name": "kalman"}},  # replaced in every cell by the cell's estimator
    "estimator_options": {"particle": {"particles": 50}},
    "factors": [0.5, 1.0, 2.0], "g_des": [0.5], "rollouts": 2, "sessions": 2,
    "estimators": ["open_loop", "particle", "true_state"], "baselines": {"Periodic": "periodic"}, "interval": 0.9,
    "targets": {"true_state_share": 0.9, "alpha": 0.05, "no_harm": 0.01, "coverage": [0.85, 0.95]},
    "seeds": [0, 50],
}


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture
def tiny(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(TINY))
    return path


@pytest.mark.slow
def test_the_tiny_grid_writes_every_file_and_the_manifest_last(tiny, tmp_path, capsys):
    out = tmp_path / "serial"
    assert main(["robustness", "--out", str(out), "--config", str(tiny), "--executor", "serial", "--no-progress"]) == 0
    manifest = json.loads((out / "MANIFEST.json").read_text())
    assert sorted(manifest["files"]) == sorted(["robustness.csv", "robustness_differences.csv",
                                                "robustness_rollouts.csv", "robustness_error.csv",
                                                "robustness_sessions.csv", "robustness_targets.csv",
                                                "robustness.png", "report.md"])
    assert all((out / name).stat().st_mtime <= (out / "MANIFEST.json").stat().st_mtime for name in manifest["files"])
    cells = _rows(out / "robustness.csv")
    assert len(cells) == 2 * 3 * 4  # seed sets × factors × (three estimators + one baseline)
    assert {r["seed_set"] for r in cells} == {"0", "50"}
    truth = [r for r in cells if r["method"] == "EMPC[true_state]"]
    assert all(float(r["g_rmse"]) == 0.0 and float(r["interval_coverage"]) == 1.0 for r in truth)
    rollouts = _rows(out / "robustness_rollouts.csv")
    # per seed set, estimators: 2 rollouts × 2 sessions; baseline: 2 × 1
    assert len(rollouts) == 2 * 3 * (3 * 2 * 2 + 1 * 2)
    assert sorted({int(r["rollout"]) for r in rollouts}) == [0, 1, 50, 51]
    # the paired differences: the same seeds, so rollout i of each method is a pair
    by = {(r["seed_set"], r["factor"], r["method"], r["rollout"]): float(r["satisfaction"])
          for r in rollouts if r["session"] == "1"}
    diffs = _rows(out / "robustness_differences.csv")
    for d in diffs:
        if d["reference"] == "EMPC[open_loop]" and d["seed_set"] != "pooled":
            mine = [by[(d["seed_set"], d["factor"], d["method"], str(i))] for i in (int(d["seed_set"]), int(d["seed_set"]) + 1)]
            ref = [by[(d["seed_set"], d["factor"], "EMPC[open_loop]", str(i))] for i in (int(d["seed_set"]), int(d["seed_set"]) + 1)]
            assert float(d["satisfaction_diff_mean"]) == pytest.approx(sum(mine) / 2 - sum(ref) / 2, abs=1e-12)
            assert int(d["pairs"]) == 2
    pooled = [d for d in diffs if d["seed_set"] == "pooled"]
    assert pooled and all(int(d["pairs"]) == 4 for d in pooled)
    sessions = _rows(out / "robustness_sessions.csv")
    assert {r["session"] for r in sessions} == {"1", "2"}
    errors = _rows(out / "robustness_error.csv")
    assert len(errors) == 3 * 3 * 4  # factors × estimators × steps
    report = (out / "report.md").read_text()
    assert "## The targets" in report and "seeds 0, f = 0.5, g_des = 0.5" in report and "cover the true g" in report
    assert "pooled, f = 1, g_des = 0.5" in report and "Wilcoxon signed-rank" in report
    assert "oracle" not in report.lower() and "upper bound" not in report.lower()
    assert "--seed 0 50" in report
    assert "the robustness targets:" in capsys.readouterr().out


@pytest.mark.subprocess
def test_the_csvs_do_not_depend_on_the_executor(tiny, tmp_path):
    for name, extra in (("serial", ["--executor", "serial"]), ("process", ["--executor", "process", "--workers", "2"])):
        assert main(["robustness", "--out", str(tmp_path / name), "--config", str(tiny), "--no-progress", *extra]) == 0
    for csv_name in ("robustness.csv", "robustness_rollouts.csv", "robustness_error.csv", "robustness_sessions.csv"):
        assert (tmp_path / "serial" / csv_name).read_bytes() == (tmp_path / "process" / csv_name).read_bytes()


@pytest.mark.slow
def test_seed_sets_from_the_command_line_and_their_errors(tiny, tmp_path, capsys):
    out = tmp_path / "one"
    assert main(["robustness", "--out", str(out), "--config", str(tiny), "--executor", "serial", "--no-progress",
                 "--seed", "50"]) == 0
    assert {r["seed_set"] for r in _rows(out / "robustness.csv")} == {"50"}
    assert not any(d["seed_set"] == "pooled" for d in _rows(out / "robustness_differences.csv"))
    # a set run alone is the same set run among others: its rows depend on its seeds only
    both = tmp_path / "both"
    assert main(["robustness", "--out", str(both), "--config", str(tiny), "--executor", "serial", "--no-progress"]) == 0
    alone = _rows(out / "robustness_rollouts.csv")
    assert alone == [r for r in _rows(both / "robustness_rollouts.csv") if r["seed_set"] == "50"]
    assert main(["robustness", "--out", str(tmp_path / "x"), "--config", str(tiny), "--no-progress",
                 "--seed", "0", "1"]) == 2
    assert "--seed: seeds: the sets from 0 and 1 share seeds with 2 rollouts each" in capsys.readouterr().err


def test_a_bad_robustness_config_names_the_file_and_key(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({**TINY, "sessions": 0}))
    with pytest.raises(ConfigError, match=r"bad.yaml: sessions: .*\(got 0\)"):
        load_robustness_config(path)
    path.write_text(yaml.safe_dump({**TINY, "factors": [1.0, -2.0]}))
    with pytest.raises(ConfigError, match=r"bad.yaml: factors: every factor must be > 0 \(got -2.0\)"):
        load_robustness_config(path)
    # a repeated factor or persona would count its rollouts twice in every interval and target
    for key, values, shown in (("factors", [0.5, 1.0, 1.0], "1"), ("g_des", [0.5, 0.5], "0.5")):
        path.write_text(yaml.safe_dump({**TINY, key: values}))
        with pytest.raises(ConfigError, match=rf"bad.yaml: {key}: {shown} is given twice; give each value once"):
            load_robustness_config(path)


def _recompute(rollouts_csv, differences_csv, targets_csv, margin):
    """Every interval and p of robustness_differences.csv and robustness_targets.csv, recomputed
    from robustness_rollouts.csv alone (first sessions, by seed set in order, rollouts by seed)."""
    import numpy as np

    from empc_core.experiments.paired import paired_difference

    rows = _rows(rollouts_csv)
    sets = list(dict.fromkeys(r["seed_set"] for r in rows))
    by: dict[tuple, list[tuple[int, float]]] = {}
    for r in rows:
        if r["session"] == "1":
            by.setdefault((r["method"], r["factor"], r["g_des"], r["seed_set"]), []).append(
                (int(r["rollout"]), float(r["satisfaction"])))

    def sat(m, f, g, s):
        keys = sets if s == "pooled" else [s]
        return np.array([v for k in keys for _, v in sorted(by[(m, f, g, k)])])

    diffs = _rows(differences_csv)
    assert diffs
    found = {}
    for d in diffs:
        mine = paired_difference(sat(d["method"], d["factor"], d["g_des"], d["seed_set"]),
                                 sat(d["reference"], d["factor"], d["g_des"], d["seed_set"]))
        # the published values are the floats themselves (repr), so they agree exactly
        assert (float(d["satisfaction_diff_mean"]), float(d["diff_lo_95"]), float(d["diff_hi_95"]),
                float(d["p_wilcoxon"]), int(d["pairs"])) == (mine.mean, mine.lo, mine.hi, mine.p, mine.n), d
        found[(d["seed_set"], d["factor"], d["g_des"], d["method"], d["reference"])] = mine
    targets = [t for t in _rows(targets_csv) if t["target"].startswith("no_harm")]
    assert targets
    for t in targets:
        mine = found[(t["seed_set"], t["factor"], t["g_des"], "EMPC[particle]", "EMPC[open_loop]")]
        bound = -margin * mine.reference
        assert float(t["diff_lo_95"]) == mine.lo and float(t["bound"]) == bound and float(t["p_wilcoxon"]) == mine.p
        assert t["met"] == str(mine.lo > bound)  # decided by the interval alone
        assert t["rule"].startswith("non-inferiority")
    return len(diffs)


def test_every_p_and_interval_recomputes_from_the_published_files(tiny, tmp_path):
    out = tmp_path / "run"
    assert main(["robustness", "--out", str(out), "--config", str(tiny), "--executor", "serial", "--no-progress"]) == 0
    assert _recompute(out / "robustness_rollouts.csv", out / "robustness_differences.csv",
                      out / "robustness_targets.csv", TINY["targets"]["no_harm"]) > 0
    # full precision: no value is cut to six decimals
    assert any(len(r["satisfaction"].split(".")[-1]) > 6 for r in _rows(out / "robustness_rollouts.csv"))


def test_the_report_names_the_seed_role_the_rules_and_the_person_spread(tiny, tmp_path):
    cfg = yaml.safe_load(tiny.read_text())
    cfg["design_seeds"] = [0]
    cfg["base"]["responder"]["options"]["true_user"]["person_spread"] = 0.2
    cfg["targets"]["no_harm_factors"] = [0.5, 1.0]
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(cfg))
    out = tmp_path / "design"
    assert main(["robustness", "--out", str(out), "--config", str(path), "--executor", "serial", "--no-progress",
                 "--seed", "0"]) == 0
    report = (out / "report.md").read_text()
    assert "This run's sets are **design** seeds" in report and "Design seeds (the config's `design_seeds`): 0–1" in report
    assert "log-sd 0.2 per person" in report
    assert "no_harm: non-inferiority: the 95 % interval's lower bound above −1.00% of the reference" in report
    assert "decided by non-inferiority" in report and "the rank test beside it: Wilcoxon p =" in report
    kinds = {(t["target"], t["factor"]) for t in _rows(out / "robustness_targets.csv")}
    assert ("no_harm", "0.5") in kinds and ("no_harm", "1.0") in kinds
    out = tmp_path / "evaluation"
    assert main(["robustness", "--out", str(out), "--config", str(path), "--executor", "serial", "--no-progress",
                 "--seed", "50"]) == 0
    assert "This run's sets are **evaluation** seeds: no design choice saw them" in (out / "report.md").read_text()


def test_a_no_harm_factor_outside_the_grid_is_refused(tmp_path):
    cfg = {**TINY, "targets": {**TINY["targets"], "no_harm_factors": [1.1]}}
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(cfg))
    with pytest.raises(ConfigError, match=r"c.yaml: targets.no_harm_factors: 1.1 is not one of the factors \(0.5, 1, 2\)"):
        load_robustness_config(path)


def test_seed_role():
    from empc_core.experiments.robustness import seed_role

    assert seed_role([1000, 1100], 30, [100, 200]) == "evaluation"
    assert seed_role([100, 200], 30, [100, 200, 300]) == "design"
    assert seed_role([100, 1000], 30, [100]) == "mixed"
    assert seed_role([120], 30, [100]) == "mixed"  # 120..149 meets 100..129
