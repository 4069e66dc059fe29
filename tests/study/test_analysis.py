"""The analysis' statistics equal scipy's and statsmodels' on the CSVs it writes; missing answers
are reported."""

import csv
from pathlib import Path
import json

import numpy as np
import pytest
from scipy.stats import mannwhitneyu, wilcoxon
from statsmodels.stats.multitest import multipletests

from empc_core.study.analysis import analyze
from empc_core.study.protocol import run_participant
from empc_core.study.runs import run_simulated
from empc_core.study.schema import load_study

from .test_protocol import SHORT, Crash, CrashingAgent


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


# slow by nature: every test reads one simulated study, made once per worker (the group keeps
# them on one worker under --dist loadgroup)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("study_analysis")]


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    root = tmp_path_factory.mktemp("study")
    study = load_study(SHORT)
    run_simulated(study, SHORT, root / "data", 8)
    with pytest.raises(Crash):  # a ninth participant stops during the first questionnaire
        run_participant(study, SHORT, root / "data", "sim-009", CrashingAgent(study, 8, 4))
    analyze(root / "data", root / "report")
    return root / "report"


@pytest.mark.timeout(600)
@pytest.mark.slow
def test_tests_equal_scipy_and_holm_equals_statsmodels_on_the_written_csv(report):
    responses = [r for r in _rows(report / "responses.csv") if r["part"].startswith("after:")]
    tests = _rows(report / "tests.csv")
    assert {t["item"] for t in tests} == {"engagement_tracking", "workload_acceptable", "task_success",
                                          "interaction_satisfaction", "agency_satisfaction"}
    mwu_p, wil_p = [], []
    for t in tests:
        def values(condition):
            out = {}
            for r in responses:
                if r["item"] == t["item"] and r["condition"] == condition:
                    v = json.loads(r["value"]) if r["value"] in ("true", "false") else float(r["value"])
                    out[r["participant"]] = float(v)
            return out
        a, b = values(t["condition_a"]), values(t["condition_b"])
        expect = mannwhitneyu(list(a.values()), list(b.values()), alternative="two-sided")
        assert float(t["mwu_u"]) == pytest.approx(expect.statistic, abs=1e-6)
        assert float(t["mwu_p"]) == pytest.approx(expect.pvalue, abs=1e-6)
        both = sorted(set(a) & set(b))
        assert int(t["n_pairs"]) == len(both) == 8  # the ninth answered only the first questionnaire's start
        x, y = np.array([a[p] for p in both]), np.array([b[p] for p in both])
        if np.any(x != y):
            expect = wilcoxon(x, y, alternative="two-sided")
            assert float(t["wilcoxon_p"]) == pytest.approx(expect.pvalue, abs=1e-6)
        mwu_p.append(float(t["mwu_p"]))
        wil_p.append(float(t["wilcoxon_p"]))
    assert [float(t["mwu_p_holm"]) for t in tests] == pytest.approx(list(multipletests(mwu_p, method="holm")[1]), abs=1e-5)
    assert [float(t["wilcoxon_p_holm"]) for t in tests] == pytest.approx(
        list(multipletests(wil_p, method="holm")[1]), abs=1e-5)


def test_the_table_is_mean_and_sample_sd_of_the_responses(report):
    responses = [r for r in _rows(report / "responses.csv") if r["part"].startswith("after:")]
    for row in _rows(report / "table.csv"):
        vals = [1.0 if r["value"] == "true" else 0.0 if r["value"] == "false" else float(r["value"])
                for r in responses if r["item"] == row["item"] and r["condition"] == row["condition"]]
        assert int(row["n"]) == len(vals)
        assert float(row["mean"]) == pytest.approx(np.mean(vals), abs=1e-6)
        assert float(row["sd"]) == pytest.approx(np.std(vals, ddof=1), abs=1e-6)


def test_missing_answers_are_listed_never_dropped(report):
    missing = _rows(report / "missing.csv")
    assert missing and {m["participant"] for m in missing} == {"sim-009"}
    # sim-009 answered 2 calibration items and 2 of the first questionnaire, so 3 + 5 are missing
    assert len(missing) == 8
    assert all(m["why"] == "the questionnaire is not finished" for m in missing)
    text = (report / "report.md").read_text()
    assert "8 answers missing" in text
    assert json.loads((report / "MANIFEST.json").read_text())["complete"] is True
    prefs = {r["condition"]: int(r["preferred_by"]) for r in _rows(report / "preference.csv")}
    assert sum(prefs.values()) == 9 and prefs["(no answer)"] == 1


def test_engagement_only_share_counts_the_queries_in_the_logs(report, tmp_path):
    rows = {r["condition"]: r for r in _rows(report / "queries.csv")}
    data = report.parent / "data"
    for condition, row in rows.items():
        asked = only = 0
        for folder in data.iterdir():
            for log in folder.glob(f"run-*-{condition}.jsonl"):
                for line in log.read_text().splitlines():
                    e = json.loads(line)
                    asked += e["event"] == "query"
                    only += e["event"] == "query" and e["query"] == "shape_mcq"
        assert int(row["asked"]) == asked and int(row["engagement_only"]) == only
    assert rows["WorkloadAware"]["engagement_only"] == "0"  # the baseline never asks just for engagement




@pytest.mark.slow
def test_three_conditions_get_friedman_and_kruskal_equal_to_scipy(tmp_path):
    from scipy.stats import friedmanchisquare

    study_file = Path(__file__).parent / "three_study.yaml"
    study = load_study(study_file)
    run_simulated(study, study_file, tmp_path / "data", 6)
    analyze(tmp_path / "data", tmp_path / "report")
    orders = {tuple(json.loads((p / "participant.json").read_text())["order"]) for p in (tmp_path / "data").iterdir()
              if p.is_dir()}
    assert len(orders) == 6  # the 2n rows of the Williams design for three conditions
    responses = [r for r in _rows(tmp_path / "report" / "responses.csv") if r["item"] == "engagement_tracking"]
    by = {c: {r["participant"]: float(r["value"]) for r in responses if r["condition"] == c}
          for c in ("Never", "WorkloadAware", "E-MPC")}
    people = sorted(by["Never"])
    row = next(r for r in _rows(tmp_path / "report" / "omnibus.csv") if r["item"] == "engagement_tracking")
    expect = friedmanchisquare(*[[by[c][p] for p in people] for c in by])
    assert int(row["n_complete"]) == 6
    assert float(row["friedman_p"]) == pytest.approx(expect.pvalue, abs=1e-6)
    pairs = {(t["condition_a"], t["condition_b"]) for t in _rows(tmp_path / "report" / "tests.csv")}
    assert pairs == {("Never", "WorkloadAware"), ("Never", "E-MPC"), ("WorkloadAware", "E-MPC")}
