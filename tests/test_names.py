"""Names that mean one thing each: the simulation study (``empc_core.experiments.simulation``,
``compare --simulation-study``) against the user study, the estimator's saved state
(``run --estimator-state``), the metrics in the core (``empc_core.metrics``), declared once.
(Their former names are refused: tests/test_compat.py.)"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from empc_core.cli import _print_metrics
from empc_core.metrics import METRIC_LABELS, METRIC_NAMES, METRICS, Metrics, metric

ROOT = Path(__file__).resolve().parents[1]


def test_the_metrics_are_declared_once_in_the_order_of_a_rollouts_row():
    assert METRIC_NAMES == ("skill_success", "engagement_acc", "workload_compliance", "satisfaction")
    assert tuple(f.name for f in dataclasses.fields(Metrics)) == METRIC_NAMES  # the record the session returns
    assert METRIC_LABELS == {"skill_success": "Skill Success", "engagement_acc": "Engagement Accuracy",
                             "workload_compliance": "Workload Compliance", "satisfaction": "Satisfaction"}
    assert all(m.unit == "fraction in [0, 1]" and m.higher_is_better for m in METRICS)
    assert metric("engagement_acc").short == "Engagement Acc."
    with pytest.raises(KeyError, match="'accuracy' is not a metric; the metrics are skill_success, engagement_acc"):
        metric("accuracy")


def test_the_csv_contract_columns_come_from_the_declaration_unchanged():
    from empc_core.experiments.aggregate import METRIC_COLUMNS

    assert METRIC_COLUMNS == ("engagement_acc_mean", "engagement_acc_std", "workload_compliance_mean",
                              "workload_compliance_std", "satisfaction_mean", "satisfaction_std", "skill_success_mean")


def test_the_terminal_and_the_monitor_show_the_declared_labels(capsys):
    from empc_core.viz.explain import metrics_markdown

    values = {"skill_success": 1.0, "engagement_acc": 0.75, "workload_compliance": 0.5, "satisfaction": 0.25,
              "extra": 0.125}
    _print_metrics(values)
    out = capsys.readouterr().out.splitlines()
    assert out[3].split() == ["Engagement", "Accuracy", "0.750", "1", "-", "RMS(g_t", "-", "g_des):", "engagement",
                              "on", "target"]
    assert out[-1].split() == ["extra", "0.125"]  # a key that is not a metric is shown as it is
    table = metrics_markdown(values).splitlines()
    assert table[2:] == ["| Skill Success | 1.000 |", "| Engagement Accuracy | 0.750 |",
                         "| Workload Compliance | 0.500 |", "| Satisfaction | 0.250 |", "| extra | 0.125 |"]


def test_a_file_that_is_no_estimator_state_is_refused_naming_it(tmp_path, capsys):
    from empc_core.cli import main

    state = tmp_path / "me.json"
    state.write_text("[1, 2]\n")
    assert main(["run", str(ROOT / "configs/feeding_particle.yaml"), "--quiet", "--estimator-state", str(state)]) == 2
    assert capsys.readouterr().err == (f"error: {state}: not an estimator state (a JSON object with an 'estimator' "
                                       "key)\n")
    state.write_text('{"estimator": "particle", "queries": ["nope"]}\n')
    assert main(["run", str(ROOT / "configs/feeding_particle.yaml"), "--quiet", "--estimator-state", str(state)]) == 2
    assert "estimator state: not the particle filter's" in capsys.readouterr().err
