"""Names that mean one thing each, and their former spellings kept working: the simulation study
(``empc_core.experiments.simulation``, ``compare --simulation-study``) against the user study,
the estimator's saved state (``run --estimator-state``), the metrics in the core
(``empc_core.metrics``), declared once."""

from __future__ import annotations

import dataclasses
import importlib
import sys
from pathlib import Path

import pytest

from empc_core.cli import _print_metrics, build_parser
from empc_core.metrics import METRIC_LABELS, METRIC_NAMES, METRICS, Metrics, metric

ROOT = Path(__file__).resolve().parents[1]


def _fresh_import(name: str):
    sys.modules.pop(name, None)
    return importlib.import_module(name)


def test_the_former_simulation_study_module_warns_and_gives_the_same_objects():
    from empc_core.experiments import simulation

    with pytest.warns(FutureWarning, match=r"empc_core\.experiments\.study is deprecated: import from "
                                           r"empc_core\.experiments\.simulation \(StudyConfig.*SimulationConfig"):
        old = _fresh_import("empc_core.experiments.study")
    assert old.StudyConfig is simulation.SimulationConfig
    assert old.load_study_config is simulation.load_simulation_config
    assert old.study_jobs is simulation.simulation_jobs
    assert old.run_study is simulation.run_simulation
    assert old.PAPER_STUDY == simulation.PAPER_SIMULATION == ROOT / "empc_core" / "defaults" / "paper_sim.yaml"
    assert old.Job is simulation.Job and old.run_jobs is simulation.run_jobs and old.job_label is simulation.job_label
    assert all(hasattr(old, n) for n in old.__all__)


def test_the_former_metrics_module_warns_and_gives_the_same_objects():
    import empc_core.metrics as core

    with pytest.warns(FutureWarning, match=r"empc_core\.experiments\.metrics is deprecated: import from empc_core\.metrics"):
        old = _fresh_import("empc_core.experiments.metrics")
    assert set(old.__all__) == set(core.__all__)
    assert all(getattr(old, n) is getattr(core, n) for n in core.__all__)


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


@pytest.mark.parametrize("old, new, dest, words", [
    ("--study", "--simulation-study", "simulation_study", ["compare", "configs/feeding.yaml", "--out", "out/x"]),
    ("--user-profile", "--estimator-state", "estimator_state", ["run", "configs/feeding.yaml"]),
])
def test_a_former_option_gives_its_value_to_the_new_one_with_a_note(capsys, old, new, dest, words):
    parser = build_parser()
    args = parser.parse_args([*words, new, "a.yaml"])
    assert getattr(args, dest) == Path("a.yaml") and capsys.readouterr().err == ""
    args = parser.parse_args([*words, old, "b.yaml"])
    assert getattr(args, dest) == Path("b.yaml")
    assert capsys.readouterr().err == f"note: {old} is deprecated: use {new} (the same value)\n"
    assert getattr(parser.parse_args(words), dest) is None


@pytest.mark.slow
def test_run_with_the_former_user_profile_option_still_saves_the_state(tmp_path, capsys):
    from empc_core.cli import main

    state = tmp_path / "me.json"
    assert main(["run", str(ROOT / "configs/feeding_particle.yaml"), "--quiet", "--user-profile", str(state)]) == 0
    captured = capsys.readouterr()
    assert "note: --user-profile is deprecated: use --estimator-state" in captured.err
    assert f"wrote the estimator's state (particle) to {state}" in captured.out and state.is_file()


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
