"""The study's aggregates on tiny hand-made grids: means, standard deviations (the population
standard deviation over rollouts, ``ddof = 0``, as docs/cli.md and report.md say), the
Mann-Whitney p-values (checked against an exact permutation count written here), the choice of
a tuned option, and the whole ``empc reproduce`` pipeline on a domain whose every number has a
closed form."""

from __future__ import annotations

import csv
import itertools
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from empc_core.experiments.aggregate import METRIC_COLUMNS, StudyResults, mann_whitney, metric_row
from empc_core.experiments.outputs import tables
from empc_core.experiments.simulation import SimulationConfig, run_simulation, simulation_jobs

# ---------------------------------------------------------------- metric_row


def test_metric_row_means_and_population_std_by_hand():
    # rows: (skill_success, engagement_acc, workload_compliance, satisfaction) per rollout
    values = np.array([[1.0, 0.2, 1.0, 0.6],
                       [0.5, 0.4, 1.0, 0.3],
                       [0.0, 0.9, 0.4, 0.0]])
    row = dict(zip(METRIC_COLUMNS, metric_row(values)))
    assert list(row) == ["engagement_acc_mean", "engagement_acc_std", "workload_compliance_mean",
                         "workload_compliance_std", "satisfaction_mean", "satisfaction_std", "skill_success_mean"]
    # engagement: mean 0.5; deviations −0.3, −0.1, 0.4; Σd² = 0.26; population var 0.26/3
    assert row["engagement_acc_mean"] == pytest.approx(0.5, abs=1e-12)
    assert row["engagement_acc_std"] == pytest.approx(math.sqrt(0.26 / 3), abs=1e-12)  # 0.2943920
    assert row["engagement_acc_std"] != pytest.approx(math.sqrt(0.26 / 2), abs=1e-3)  # not the sample std 0.3605551
    # compliance: mean 0.8; deviations 0.2, 0.2, −0.4; Σd² = 0.24 → std √0.08 = 0.2828427
    assert row["workload_compliance_mean"] == pytest.approx(0.8, abs=1e-12)
    assert row["workload_compliance_std"] == pytest.approx(math.sqrt(0.08), abs=1e-12)
    # satisfaction: mean 0.3; deviations 0.3, 0, −0.3; Σd² = 0.18 → std √0.06 = 0.2449490
    assert row["satisfaction_mean"] == pytest.approx(0.3, abs=1e-12)
    assert row["satisfaction_std"] == pytest.approx(math.sqrt(0.06), abs=1e-12)
    assert row["skill_success_mean"] == pytest.approx(0.5, abs=1e-12)


# ---------------------------------------------------------------- Mann-Whitney


def exact_two_sided_p(a, b) -> float:
    """P(|U − mn/2| ≥ |U_obs − mn/2|) over every relabelling of the pooled sample (no ties)."""
    pooled = list(a) + list(b)
    m, n = len(a), len(b)

    def u(x, y):
        return sum((xi > yj) + 0.5 * (xi == yj) for xi in x for yj in y)

    obs = abs(u(a, b) - m * n / 2)
    hits = total = 0
    for idx in itertools.combinations(range(m + n), m):
        x = [pooled[i] for i in idx]
        y = [pooled[i] for i in range(m + n) if i not in idx]
        total += 1
        hits += abs(u(x, y) - m * n / 2) >= obs - 1e-12
    return hits / total


@pytest.mark.parametrize("a, b, by_hand", [
    ([1, 2, 3], [4, 5, 6], 2 / 20),           # U = 0: 2 of the C(6,3) = 20 labellings are as extreme
    ([1, 3, 5], [2, 4, 6], 14 / 20),          # U = 3: U ∈ {0..3} ∪ {6..9} holds 7 + 7 labellings
    ([0.9, 0.7, 0.8, 1.0], [0.1, 0.3, 0.2, 0.4], 2 / 70),
    ([0.5, 0.1, 0.9], [0.2, 0.3], 0.8),       # U = 4 of 6, |4 − 3| = 1: 8 of the 10 labellings
])
def test_mann_whitney_is_the_exact_two_sided_p_value(a, b, by_hand):
    assert exact_two_sided_p(a, b) == pytest.approx(by_hand, abs=1e-12)
    assert mann_whitney(np.array(a, float), np.array(b, float)) == pytest.approx(by_hand, abs=1e-12)
    assert mann_whitney(np.array(b, float), np.array(a, float)) == pytest.approx(by_hand, abs=1e-12)


def test_mann_whitney_of_equal_constant_samples_is_one_and_of_different_constants_is_small():
    assert mann_whitney(np.full(3, 0.5), np.full(4, 0.5)) == 1.0
    # both constant but different: every rollout of one beats every rollout of the other
    p = mann_whitney(np.full(4, 0.5), np.full(4, 0.7))
    assert p < 0.05
    assert mann_whitney(np.full(4, 0.5), np.array([0.5, 0.5, 0.5, 0.7])) < 1.0


# ---------------------------------------------------------------- the tables of a tiny grid

G, P, W = (0.2, 0.8), (0.5, 1.0), 0.5


def rows(*sat):
    """One rollout per satisfaction value: skill 1, engagement_acc = sat/2, compliance 1 − sat."""
    return np.array([[1.0, s / 2, 1.0 - s, s] for s in sat])


SAT = {  # (method, g_des, p_success) -> satisfaction of the two rollouts
    ("EMPC", 0.2, 0.5): (0.9, 0.7), ("EMPC", 0.2, 1.0): (0.8, 1.0),
    ("EMPC", 0.8, 0.5): (0.6, 0.6), ("EMPC", 0.8, 1.0): (0.5, 0.7),
    ("NoFakeQueries", 0.2, 0.5): (0.1, 0.3), ("NoFakeQueries", 0.2, 1.0): (0.2, 0.4),
    ("NoFakeQueries", 0.8, 0.5): (0.6, 0.6), ("NoFakeQueries", 0.8, 1.0): (0.6, 0.6),
    ("Random", 0.2, 0.5): (0.9, 0.7), ("Random", 0.2, 1.0): (0.8, 1.0),
    ("Random", 0.8, 0.5): (0.2, 0.2), ("Random", 0.8, 1.0): (0.2, 0.2),
}
TUNED = {  # (g_des, p_success) -> {gamma: satisfaction of the two rollouts}
    (0.2, 0.5): {2.0: (0.5, 0.5), 1.0: (0.7, 0.5)},  # 1.0 wins (0.6 > 0.5)
    (0.2, 1.0): {2.0: (0.5, 0.5), 1.0: (0.4, 0.6)},  # a tie: the value listed first (2.0)
    (0.8, 0.5): {2.0: (0.1, 0.1), 1.0: (0.0, 0.0)},
    (0.8, 1.0): {2.0: (0.0, 0.0), 1.0: (0.3, 0.1)},
}


def tiny_config() -> SimulationConfig:
    return SimulationConfig.model_validate({
        "base": {"domain": {"name": "feeding"}}, "rollouts": 2,
        "grid": {"g_des": list(G), "p_success": list(P), "tau_w": [W]},
        "p_success_key": "domain.options.p_success",
        "methods": {"EMPC": {"policy": "empc"}, "NoFakeQueries": {"policy": "no_fake_queries"},
                    "Random": {"policy": "random"},
                    "WorkloadAware": {"policy": "workload_aware",
                                      "tune": {"option": "gamma_scale", "values": [2.0, 1.0]}}},
        "table1": {"p_success": 1.0, "tau_w": W}, "fig3b": {"g_des": 0.2},
        "fig4a": ["EMPC", "NoFakeQueries"], "fig4b": ["EMPC", "Random"],
        "appendix": {"query_impact": {"method": "EMPC", "hard": "draw_points", "easy": "shape_mcq", "values": [1.0]},
                     "lambda_g": {"method": "EMPC", "values": [0.01]}},
        "table1_tolerance": 0.1, "significance_level": 0.05,
    })


def rows_against(*sat):
    """Like rows(), but the other metrics fall as satisfaction rises (tuning must read the
    satisfaction column, not some mix of the four)."""
    return np.array([[1.0 - s, 1.0 - s, 1.0 - s, s] for s in sat])


def tiny_results(reverse: bool = False) -> StudyResults:
    raw = {((m,), g, p, W): rows(*s) for (m, g, p), s in SAT.items()}
    for (g, p), by_gamma in TUNED.items():
        for gamma, s in sorted(by_gamma.items(), reverse=reverse):  # jobs may finish in any order
            raw[(("WorkloadAware", gamma), g, p, W)] = rows_against(*s)
    for g in G:
        for p in P:
            raw[(("A2", 1.0), g, p, W)] = rows(0.5, 0.5)
            raw[(("A3", 0.01), g, p, W)] = rows(0.25, 0.75)
    return StudyResults.from_jobs(raw, {"WorkloadAware": [2.0, 1.0]})


def as_dicts(table):
    header, body = table
    return [dict(zip(header, r)) for r in body]


@pytest.mark.parametrize("reverse", [False, True])
def test_tuning_takes_the_best_mean_satisfaction_and_ties_go_to_the_value_listed_first(reverse):
    res = tiny_results(reverse)
    assert res.chosen == {("WorkloadAware", 0.2, 0.5, W): 1.0, ("WorkloadAware", 0.2, 1.0, W): 2.0,
                          ("WorkloadAware", 0.8, 0.5, W): 2.0, ("WorkloadAware", 0.8, 1.0, W): 1.0}
    np.testing.assert_allclose(res.satisfaction("WorkloadAware", 0.2, 0.5, W), [0.7, 0.5])
    tuning = as_dicts(tables(tiny_config(), res)["tuning"])
    assert [(r["g_des"], r["p_success"], r["value"], round(r["satisfaction_mean"], 12)) for r in tuning] == [
        (0.2, 0.5, 1.0, 0.6), (0.2, 1.0, 2.0, 0.5), (0.8, 0.5, 2.0, 0.1), (0.8, 1.0, 1.0, 0.2)]


def test_table1_is_the_cell_p_success_1_by_hand():
    t1 = {(r["g_des"], r["method"]): r for r in as_dicts(tables(tiny_config(), tiny_results())["table1"])}
    assert len(t1) == 2 * 4
    r = t1[(0.2, "EMPC")]  # satisfaction (0.8, 1.0)
    assert r["satisfaction_mean"] == pytest.approx(0.9) and r["satisfaction_std"] == pytest.approx(0.1)
    assert r["engagement_acc_mean"] == pytest.approx(0.45) and r["engagement_acc_std"] == pytest.approx(0.05)
    assert r["workload_compliance_mean"] == pytest.approx(0.1) and r["workload_compliance_std"] == pytest.approx(0.1)
    assert r["skill_success_mean"] == 1.0
    r = t1[(0.8, "WorkloadAware")]  # the tuned value 1.0 at (0.8, 1.0): (0.3, 0.1)
    assert r["satisfaction_mean"] == pytest.approx(0.2) and r["satisfaction_std"] == pytest.approx(0.1)


def test_fig3b_pools_over_p_success_with_the_population_std():
    fig = {(r["tau_w"], r["method"]): r for r in as_dicts(tables(tiny_config(), tiny_results())["fig3b"])}
    r = fig[(W, "EMPC")]  # g_des 0.2: (0.9, 0.7, 0.8, 1.0), mean 0.85, deviations ±0.05, ±0.15
    assert r["satisfaction_mean"] == pytest.approx(0.85)
    assert r["satisfaction_std"] == pytest.approx(math.sqrt(0.0125))  # 0.1118034; sample std 0.1290994
    r = fig[(W, "WorkloadAware")]  # chosen: (0.7, 0.5) at p 0.5 and (0.5, 0.5) at p 1.0
    assert r["satisfaction_mean"] == pytest.approx(0.55)
    assert r["satisfaction_std"] == pytest.approx(math.sqrt((0.15**2 + 3 * 0.05**2) / 4))


def test_fig3a_and_figA_rows_by_hand():
    tabs = tables(tiny_config(), tiny_results())
    fig3a = {(r["g_des"], r["p_success"], r["method"]): r for r in as_dicts(tabs["fig3a"])}
    assert len(fig3a) == 2 * 2 * 4
    assert fig3a[(0.8, 0.5, "EMPC")]["satisfaction_std"] == 0.0
    assert fig3a[(0.2, 0.5, "NoFakeQueries")]["satisfaction_mean"] == pytest.approx(0.2)
    a2 = as_dicts(tabs["figA2"])
    assert [(r["g_des"], r["impact_hard"], r["impact_easy"]) for r in a2] == [(0.2, 1.0, 0.5), (0.8, 1.0, 0.5)]
    assert all(r["satisfaction_mean"] == pytest.approx(0.5) and r["satisfaction_std"] == 0.0 for r in a2)
    a3 = as_dicts(tabs["figA3"])
    assert all(r["satisfaction_mean"] == pytest.approx(0.5) and r["satisfaction_std"] == pytest.approx(0.25) for r in a3)


def test_fig4_p_values_by_hand():
    tabs = tables(tiny_config(), tiny_results())
    fig4a = {(r["g_des"], r["method"]): r for r in as_dicts(tabs["fig4a"])}
    assert list(as_dicts(tabs["fig4a"])[0]) == ["g_des", "method", "satisfaction_mean", "satisfaction_std",
                                                "p_value_vs_EMPC"]
    assert fig4a[(0.2, "EMPC")]["p_value_vs_EMPC"] is None
    # g_des 0.2: EMPC (0.9, 0.7, 0.8, 1.0) against (0.1, 0.3, 0.2, 0.4): U = 0, exact p = 2/70
    assert fig4a[(0.2, "NoFakeQueries")]["p_value_vs_EMPC"] == pytest.approx(2 / 70, abs=1e-12)
    assert fig4a[(0.2, "NoFakeQueries")]["satisfaction_mean"] == pytest.approx(0.25)
    assert fig4a[(0.2, "NoFakeQueries")]["satisfaction_std"] == pytest.approx(math.sqrt(0.0125))
    fig4b = {(r["g_des"], r["method"]): r for r in as_dicts(tabs["fig4b"])}
    # identical samples at g_des 0.2: p = 1
    assert fig4b[(0.2, "Random")]["p_value_vs_EMPC"] == pytest.approx(1.0)
    # g_des 0.8: EMPC (0.6, 0.6, 0.5, 0.7) against four 0.2s: every pair won
    assert fig4b[(0.8, "Random")]["p_value_vs_EMPC"] < 0.05


def test_satisfaction_and_pooled_take_the_condition_by_keyword():
    res = tiny_results()
    np.testing.assert_allclose(res.satisfaction("EMPC", g_des=0.2, p_success=1.0), [0.8, 1.0])
    np.testing.assert_allclose(res.satisfaction("EMPC", p_success=0.5, g_des=0.8), [0.6, 0.6])
    assert res.pooled("EMPC", tau_w=W).shape == (8, 4)
    assert StudyResults.values(res.main, 1) == [0.2, 0.8] and StudyResults.values(res.main, 2) == [0.5, 1.0]


def test_pooled_names_what_is_missing():
    with pytest.raises(KeyError, match="no results for 'Nope' at g_des=0.2"):
        tiny_results().pooled("Nope", 0.2)


# ---------------------------------------------------------------- the whole pipeline, closed form

A = math.exp(-0.5)
T = 3
CSV = 5e-7  # the CSVs carry six decimals


def study_file(tmp_path: Path) -> Path:
    """A YAML domain where an unassisted attempt succeeds with p_success (0 or 1) and an
    assisted one always; NeverQuery never asks, AlwaysQuery asks the hard assistive query."""
    base = {"domain": {"name": "yaml", "options": {
        "skills": {"a": ""},
        "queries": {"help": {"q_d": 2, "q_rd": 2, "impact": 1.0, "assists": ["a"], "form": "points"},
                    "chat": {"q_d": 1, "q_rd": 1, "impact": 0.5, "options": ["x", "y"]}},
        "confidence": {"model": "oracle"}, "p_success": 1.0, "p_assisted": 1.0, "plan": ["a"]}},
        "task": {"steps": T}}
    cfg = {"base": base, "rollouts": 2, "grid": {"g_des": [0.2, 0.8], "p_success": [0.0, 1.0], "tau_w": [0.15, 0.5]},
           "p_success_key": "domain.options.p_success",
           # report.md reads these three names; NoEngagementTrack's runs equal EMPC's, so the study
           # runs them once and files the results under both
           "methods": {"EMPC": {"policy": "never_query"}, "NoWorkloadCst": {"policy": "always_query"},
                       "NoEngagementTrack": {"policy": "never_query"}},
           "table1": {"p_success": 1.0, "tau_w": 0.5}, "fig3b": {"g_des": 0.8},
           "fig4a": ["EMPC", "NoWorkloadCst"], "fig4b": ["EMPC", "NoEngagementTrack"],
           "appendix": {"query_impact": {"method": "NoWorkloadCst", "hard": "help", "easy": "chat", "values": [0.5]},
                        "lambda_g": {"method": "EMPC", "values": [0.016666666666666666]}},
           "table1_tolerance": 0.1, "significance_level": 0.05}
    path = tmp_path / "tiny_study.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def closed_form(method: str, g_des: float, p: float, tau_w: float, impact: float = 1.0):
    """(skill, engagement_acc, compliance, satisfaction) of one rollout."""
    t = np.arange(1, T + 1)
    if method != "NoWorkloadCst":  # never asks: g_t = 0.1·a^t, w_t = 0, success iff p = 1 (3 attempts)
        g, w, ok = 0.1 * A**t, np.zeros(T), np.full(T, p == 1.0)
    else:  # asks `help` once per step (the first attempt succeeds): g_t = K + a^t (0.1 − K), w_t = 0.1·t
        g, w, ok = impact + A**t * (0.1 - impact), 0.1 * t, np.ones(T, bool)
    sat = np.where((w <= tau_w) & ok, 1 - np.abs(g - g_des), 0.0)
    return ok.mean(), 1 - math.sqrt(np.mean((g - g_des) ** 2)), np.mean(w <= tau_w), sat.mean()


def read(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.slow
def test_reproduce_on_a_closed_form_domain(tmp_path):
    path = study_file(tmp_path)
    out = tmp_path / "out"
    run_simulation(path, out, progress=False)
    t1 = {(float(r["g_des"]), r["method"]): r for r in read(out / "table1.csv")}
    for g in (0.2, 0.8):
        for m in ("EMPC", "NoWorkloadCst", "NoEngagementTrack"):
            skill, acc, comp, sat = closed_form(m, g, 1.0, 0.5)
            r = t1[(g, m)]
            assert float(r["skill_success_mean"]) == pytest.approx(skill, abs=CSV)
            assert float(r["engagement_acc_mean"]) == pytest.approx(acc, abs=CSV)
            assert float(r["workload_compliance_mean"]) == pytest.approx(comp, abs=CSV)
            assert float(r["satisfaction_mean"]) == pytest.approx(sat, abs=CSV)
            assert float(r["satisfaction_std"]) == 0.0  # the two rollouts are identical here
    # fig3a at p_success = 0 pools tau_w 0.15 and 0.5: AlwaysQuery complies 1/3 or 3/3 of the steps
    fig3a = {(float(r["g_des"]), float(r["p_success"]), r["method"]): r for r in read(out / "fig3a.csv")}
    r = fig3a[(0.2, 0.0, "NoWorkloadCst")]
    comps = [closed_form("NoWorkloadCst", 0.2, 0.0, w)[2] for w in (0.15, 0.5)]
    assert comps == [pytest.approx(1 / 3), 1.0]
    assert float(r["workload_compliance_mean"]) == pytest.approx(np.mean(comps), abs=CSV)
    assert float(r["workload_compliance_std"]) == pytest.approx(np.std(comps), abs=CSV)  # 1/3 (ddof 0)
    assert float(fig3a[(0.2, 0.0, "EMPC")]["satisfaction_mean"]) == 0.0  # nothing ever succeeds
    # figA2: the hard query's impact set to 0.5 (the easy one to 0.25)
    a2 = {float(r["g_des"]): r for r in read(out / "figA2.csv")}
    sats = [closed_form("NoWorkloadCst", 0.8, p, w, impact=0.5)[3] for p in (0.0, 1.0) for w in (0.15, 0.5)]
    assert float(a2[0.8]["satisfaction_mean"]) == pytest.approx(np.mean(sats), abs=CSV)
    assert float(a2[0.8]["satisfaction_std"]) == pytest.approx(np.std(sats), abs=CSV)


def test_study_jobs_cover_the_grid_once_per_method_and_sweep():
    cfg = tiny_config()
    jobs = simulation_jobs(cfg, 2)
    keys = [j.key for j in jobs]
    assert len(keys) == len(set(keys)) == (3 + 2 + 1 + 1) * 4  # 3 methods, 2 tuned values, 2 sweeps
    j = next(j for j in jobs if j.key == (("WorkloadAware", 1.0), 0.8, 0.5, W))
    assert j.run["policy"] == {"name": "workload_aware", "options": {"gamma_scale": 1.0}}
    assert j.run["domain"]["options"]["p_success"] == 0.5
    assert j.run["user"]["g_des"] == 0.8 and j.run["user"]["tau_w"] == W and j.rollouts == 2
    a2 = next(j for j in jobs if j.key[0] == ("A2", 1.0))
    assert a2.run["user"]["impacts"] == {"draw_points": 1.0, "shape_mcq": 0.5}
    a3 = next(j for j in jobs if j.key[0] == ("A3", 0.01))
    assert a3.run["engagement"] == {"lambda_g": 0.01}


@pytest.mark.slow
def test_a_study_without_the_ablations_reports_only_the_claims_it_can_check(tmp_path):
    data = yaml.safe_load(study_file(tmp_path).read_text())
    data["methods"] = {"EMPC": {"policy": "never_query"}, "Always": {"policy": "always_query"}}
    data["fig4a"], data["fig4b"] = ["EMPC", "Always"], ["EMPC", "Always"]
    data["appendix"]["query_impact"]["method"] = "Always"
    path = tmp_path / "two_methods.yaml"
    path.write_text(yaml.safe_dump(data))
    run_simulation(path, tmp_path / "out", progress=False)
    report = (tmp_path / "out" / "report.md").read_text(encoding="utf-8")
    assert "E-MPC has the highest Satisfaction of all methods at g_des = 0.2" in report
    assert "NoWorkloadCst exceeds" not in report and "NoEngagementTrack tracks" not in report
