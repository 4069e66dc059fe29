"""End to end: the ``empc`` command as a user runs it."""

from __future__ import annotations

import csv
import functools
import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from empc_core.cli import main

ROOT = Path(__file__).resolve().parents[1]
METHODS = ["EMPC", "NoWorkloadCst", "NoEngagementTrack", "NoFakeQueries", "AlwaysQuery", "NeverQuery",
           "TaskConfidenceAware", "WorkloadAware", "Random", "Periodic"]
METRICS = ["engagement_acc_mean", "engagement_acc_std", "workload_compliance_mean", "workload_compliance_std",
           "satisfaction_mean", "satisfaction_std", "skill_success_mean"]


def _rows(path: Path) -> tuple[list[str], list[dict]]:
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        return reader.fieldnames, list(reader)


@pytest.mark.slow
def test_run_prints_table_and_metrics_and_writes_jsonl(tmp_path, capsys):
    log = tmp_path / "session.jsonl"
    assert main(["run", str(ROOT / "configs/feeding.yaml"), "--seed", "3", "--log", str(log)]) == 0
    out = capsys.readouterr().out
    for label in ("Skill Success", "Engagement Accuracy", "Workload Compliance", "Satisfaction", "step end"):
        assert label in out
    events = [json.loads(line) for line in log.read_text().splitlines()]
    assert events[0]["event"] == "session_start" and events[0]["seed"] == 3
    assert events[-1]["event"] == "session_end"
    steps = [e for e in events if e["event"] == "step_end"]
    assert [s["t"] for s in steps] == list(range(1, 11))
    decisions = [e for e in events if e["event"] == "decision"]
    assert all("planned" in d["explanation"] for d in decisions)
    # the scripted change of configs/feeding.yaml: g_des 0.5 until step 5, then 0.3
    assert [s["g_des"] for s in steps] == [0.5] * 5 + [0.3] * 5
    metrics = events[-1]["metrics"]
    assert set(metrics) == {"skill_success", "engagement_acc", "workload_compliance", "satisfaction"}


@pytest.mark.slow
def test_log_is_appended_not_overwritten(tmp_path):
    log = tmp_path / "s.jsonl"
    cfg = str(ROOT / "configs/feeding.yaml")
    main(["run", cfg, "--quiet", "--log", str(log)])
    first = log.read_text().splitlines()
    main(["run", cfg, "--quiet", "--log", str(log)])
    lines = log.read_text().splitlines()
    assert len(lines) == 2 * len(first) and lines[: len(first)] == first


def test_run_reports_bad_config_with_file_key_and_value(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("domain: {name: feeding}\nuser: {g_des: 1.5}\n")
    assert main(["run", str(bad)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "user.g_des" in err and "1.5" in err and "less than or equal to 1" in err


def test_run_unknown_policy_lists_registered(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("domain: {name: feeding}\npolicy: {name: greedy}\n")
    assert main(["run", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "policy.name" in err and "'greedy'" in err and "empc" in err and "workload_aware" in err


def test_plan_explains_decision(capsys):
    assert main(["plan", str(ROOT / "docs/examples/plan_state.json")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["policy"] == "EMPC"
    assert out["planned"][0] == out["query"]
    assert len(out["predicted_engagement"]) == len(out["predicted_workload"]) == 5
    assert out["cost"] == pytest.approx(sum(out["engagement_cost"]) + sum(out["workload_cost"]))


def test_plan_forced_when_confidence_low_and_retries_used(capsys, monkeypatch):
    state = json.loads((ROOT / "docs/examples/plan_state.json").read_text())
    state.update(confidence=0.0, attempt=2, g_des=0.0)
    monkeypatch.setattr(sys, "stdin", __import__("io").StringIO(json.dumps(state)))
    assert main(["plan", "-"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["forced"] and out["query"] == "draw_points" and out["task_assistive"]


def test_plugins_lists_builtins_and_feeding(capsys):
    assert main(["plugins"]) == 0
    out = capsys.readouterr().out
    assert "feeding" in out and "domains: feeding" in out and "robots: kinova_gen3" in out
    assert "policies: always_query, empc" in out


@pytest.mark.timeout(600)
@pytest.mark.slow
def test_bench_small_has_no_mismatches(capsys):
    # 5 instances at each small size: the bench's rows, sizes and its solver-against-enumeration
    # count; the solver's exactness itself is pinned on 90 problems by tests/test_solver.py
    assert main(["bench", "--json", "--instances", "5", "--large-instances", "1"]) == 0
    rows = json.loads(capsys.readouterr().out)
    sizes = {(r["actions"], r["horizon"], r["kernel"]) for r in rows}
    assert {(3, 5, "default"), (3, 10, "default"), (5, 8, "default"), (5, 10, "default"),
            (3, 5, "general"), (3, 10, "general")} == sizes
    assert all(r["mismatches"] == 0 for r in rows)
    assert all({"solver_ms_median", "enumeration_ms_median", "instances", "solver_ms_median_after_search"} <= set(r)
               for r in rows)
    assert {r["instances"] for r in rows if r["horizon"] == 5} == {5}


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    rc = main(["reproduce", "--out", str(out), "--rollouts", "2", "--config", str(ROOT / "empc_core/defaults/paper_sim.yaml"),
               "--no-progress"])
    assert rc == 0
    return out


@pytest.mark.xdist_group("reproduce_study")
@pytest.mark.timeout(600)
@pytest.mark.slow
def test_reproduce_writes_every_artifact(study):
    for name in ("table1", "fig3a", "fig3b", "fig4a", "fig4b", "figA1", "figA2", "figA3"):
        assert (study / f"{name}.csv").stat().st_size > 0
        assert (study / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    report = (study / "report.md").read_text()
    assert "Table I beside the paper's" in report and "Mann-Whitney" in report and "gamma_scale" in report


@pytest.mark.xdist_group("reproduce_study")
@pytest.mark.slow
def test_reproduce_csv_contract(study):
    header, rows = _rows(study / "table1.csv")
    assert header == ["g_des", "method", *METRICS]
    assert sorted({r["method"] for r in rows}) == sorted(METHODS)
    assert {float(r["g_des"]) for r in rows} == {0.2, 0.5, 0.8}
    for r in rows:
        for m in METRICS:
            assert 0.0 <= float(r[m]) <= 1.0
    header, rows = _rows(study / "fig3a.csv")
    assert header == ["g_des", "p_success", "method", *METRICS] and len(rows) == 3 * 5 * 10
    header, rows = _rows(study / "fig3b.csv")
    assert header == ["tau_w", "method", *METRICS] and len(rows) == 4 * 10
    for fig, others in (("fig4a", {"NoFakeQueries"}), ("fig4b", {"Random", "Periodic"})):
        header, rows = _rows(study / f"{fig}.csv")
        assert header == ["g_des", "method", "satisfaction_mean", "satisfaction_std", "p_value_vs_EMPC"]
        assert {r["method"] for r in rows} == {"EMPC"} | others
        for r in rows:
            assert (r["p_value_vs_EMPC"] == "") == (r["method"] == "EMPC")


@pytest.mark.subprocess
def test_module_entry_point_runs():
    res = subprocess.run([sys.executable, "-m", "empc_core.cli", "plugins"], capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 0 and "feeding" in res.stdout


@pytest.mark.slow
def test_compare_runs_the_paper_methods_on_another_domain(tmp_path):
    assert main(["compare", str(ROOT / "configs/meal_prep.yaml"), "--out", str(tmp_path), "--rollouts", "3",
                 "--simulation-study", str(ROOT / "empc_core/defaults/paper_sim.yaml"), "--no-progress"]) == 0
    header, rows = _rows(tmp_path / "compare.csv")
    assert header == ["g_des", "method", *METRICS, "p_value_vs_EMPC", "satisfaction_diff_vs_EMPC", "diff_lo_95",
                      "diff_hi_95", "verdict", "rule"]
    assert sorted({r["method"] for r in rows}) == sorted(METHODS) and len(rows) == 3 * len(METHODS)
    for r in rows:
        assert (r["p_value_vs_EMPC"] == "") == (r["method"] == "EMPC") == (r["verdict"] == "")
        assert all(0.0 <= float(r[m]) <= 1.0 for m in METRICS)
        if r["method"] != "EMPC":  # the paired difference of means is the difference of the means
            empc = next(x for x in rows if x["g_des"] == r["g_des"] and x["method"] == "EMPC")
            diff = float(r["satisfaction_diff_vs_EMPC"])
            assert diff == pytest.approx(float(r["satisfaction_mean"]) - float(empc["satisfaction_mean"]), abs=2e-6)
            assert float(r["diff_lo_95"]) <= diff + 1e-6 and diff - 1e-6 <= float(r["diff_hi_95"])
            # the verdict is the interval's alone (E-MPC − method = −(method − E-MPC))
            lo, hi, ref = float(r["diff_lo_95"]), float(r["diff_hi_95"]), float(r["satisfaction_mean"])
            expected = ("tie" if lo == hi == 0.0 else "better" if hi < 0 else "worse" if lo > 0
                        else "not worse" if hi < 0.01 * ref else "undecided")
            assert r["verdict"] == expected, r
    report = (tmp_path / "compare.md").read_text()
    assert "on `yaml`" in report and "g_des = 0.8: E-MPC" in report and "Wilcoxon signed-rank" in report
    assert "**Decision rule** (stated before the data)" in report
    verdicts = [line for line in report.splitlines() if line.startswith("- g_des = ")]
    assert len(verdicts) == 3
    for line in verdicts:
        g = line.split("g_des = ")[1].split(":")[0]
        mine = {r["method"]: r["verdict"] for r in rows if r["g_des"] == g and r["method"] != "EMPC"}
        for method, verdict in mine.items():
            assert f"{verdict} " in line and method in line
        if "worse" in mine.values():
            assert "E-MPC is below" in line
        if "tie" in mine.values() and "better" in line:
            assert "tied with" in line or "tie " in line  # a tie is listed as a tie, never as a win
    manifest = json.loads((tmp_path / "MANIFEST.json").read_text())
    assert "compare_rollouts.csv" in manifest["files"]


def test_compare_keeps_each_persona_for_the_whole_task(tmp_path):
    from empc_core.experiments.compare import compare_jobs
    from empc_core.experiments.simulation import PAPER_SIMULATION, load_simulation_config

    run = yaml.safe_load((ROOT / "configs/feeding.yaml").read_text())
    assert run["user"]["g_des_schedule"]  # the shipped config changes g_des at step 6
    jobs = compare_jobs(run, load_simulation_config(PAPER_SIMULATION), [0.8], [0.5], 1)
    assert jobs and all("g_des_schedule" not in job.run["user"] and job.run["user"]["g_des"] == 0.8 for job in jobs)
    assert run["user"]["g_des_schedule"]  # the caller's config is left as it was


def test_a_plugin_failing_mid_run_leaves_a_readable_log(tmp_path, monkeypatch, capsys):
    """An exception inside a plugin's code stops the run, and every line logged so far is a
    complete JSON event: the log is never left half written."""
    from empc_feeding.domain import FeedingDomain

    calls = {"n": 0}
    original = FeedingDomain.execute

    def flaky(self, attempt, answer, rng):
        calls["n"] += 1
        if calls["n"] == 3:
            raise RuntimeError("gripper driver crashed")
        return original(self, attempt, answer, rng)

    monkeypatch.setattr(FeedingDomain, "execute", flaky)
    cfg = tmp_path / "abstract.yaml"
    cfg.write_text("domain: {name: feeding}\n")
    log = tmp_path / "s.jsonl"
    assert main(["run", str(cfg), "--quiet", "--log", str(log)]) == 1
    err = capsys.readouterr().err
    # the patched method lives in this test file, so no plugin is to blame
    assert "error: the run stopped: code outside any plugin raised RuntimeError: gripper driver crashed" in err
    assert str(log) in err
    events = [json.loads(line) for line in log.read_text().splitlines()]
    assert events[0]["event"] == "session_start"
    assert sum(e["event"] == "attempt" for e in events) == 2 and events[-1]["event"] != "session_end"


def test_a_plugin_bug_is_reported_with_the_plugin_name(tmp_path, capsys):
    """A bad value that only a plugin's own code trips over is blamed on that plugin."""
    cfg = tmp_path / "bad_plate.yaml"
    cfg.write_text("domain: {name: feeding, options: {model: embodied}}\ntask: {steps: 2}\n")
    from empc_feeding import embodied

    cls = embodied.EmbodiedFeedingDomain
    originals = {name: getattr(cls, name) for name in ("_shape_question", "_drawing")}  # its content methods
    try:
        for name, original in originals.items():
            setattr(cls, name, functools.wraps(original)(lambda self, q, a, _original=original: _original(self, q, None)))
        assert main(["run", str(cfg), "--quiet"]) == 1
    finally:
        for name, original in originals.items():
            setattr(cls, name, original)
    err = capsys.readouterr().err
    assert "error: the run stopped: plugin 'feeding' (" in err and "embodied.py" in err
