"""A domain declared entirely in YAML runs like a plugin's."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from empc_core.config import load_run_config
from empc_core.domain import Attempt, DomainContext, TaskStep
from empc_core.errors import ConfigError
from empc_core.runner import build_session
from empc_core.testing import check_records
from empc_core.yaml_domain import YamlDomain, YamlDomainOptions

ROOT = Path(__file__).resolve().parents[1]
MEAL = ROOT / "configs" / "meal_prep.yaml"


def _options(**over):
    base = {
        "skills": {"a": "", "b": ""},
        "queries": {"help_a": {"q_d": 2, "q_rd": 2, "impact": 1.0, "assists": ["a"], "form": "points"},
                    "chat": {"q_d": 1, "q_rd": 1, "impact": 0.5, "options": ["x", "y"]}},
        "confidence": {"model": "oracle"},
        "p_success": {"a": 0.5, "b": 1.0},
        "p_assisted": 1.0,
        "plan": ["a", "b"],
    }
    return YamlDomainOptions.model_validate(base | over)


def test_example_config_runs_and_reports_the_four_metrics():
    session = build_session(load_run_config(MEAL), str(MEAL))
    assert session.domain.name == "meal_prep"
    assert set(session.domain.queries.names) == {"mark_cut_line", "confirm_done", "pick_spice"}
    result = session.run()
    assert [s.skill for s in result.steps] == ["cut", "cut", "stir", "cut", "stir", "plate", "stir", "plate", "cut", "plate"]
    # every record and metric follows from what was asked (eq. 1, eq. 3, the metric formulas)
    check_records(session, result)
    assert any(s.queries for s in result.steps)  # E-MPC asked something in this run


def test_plan_repeats_to_fill_the_steps_and_queries_keep_their_roles():
    domain = YamlDomain(_options(), DomainContext(steps=5))
    assert [s.skill for s in domain.task_plan(np.random.default_rng(0))] == ["a", "b", "a", "b", "a"]
    assert [q.name for q in domain.queries.task_assistive("a")] == ["help_a"]
    assert domain.queries.get("chat").engagement_only


@pytest.mark.parametrize("spec, outcome, expected", [
    ({"model": "oracle"}, True, 1.0), ({"model": "oracle"}, False, 0.0),
    ({"model": "constant", "value": 0.3}, False, 0.3),
    ({"model": "noisy_binary", "tpr": 1.0, "fpr": 0.0}, True, 1.0),
    ({"model": "noisy_binary", "tpr": 1.0, "fpr": 0.0}, False, 0.0),
])
def test_built_in_confidence_models(spec, outcome, expected):
    domain = YamlDomain(_options(confidence=spec), DomainContext(steps=1))
    attempt = Attempt(TaskStep(1, "a"), 0, latent={"would_succeed": outcome})
    assert domain.confidence_model.confidence(attempt, np.random.default_rng(0)) == expected


def test_noisy_binary_rates_are_the_configured_ones():
    domain = YamlDomain(_options(confidence={"model": "noisy_binary", "tpr": 0.8, "fpr": 0.25}), DomainContext(steps=1))
    rng = np.random.default_rng(1)
    ok = Attempt(TaskStep(1, "a"), 0, latent={"would_succeed": True})
    bad = Attempt(TaskStep(1, "a"), 0, latent={"would_succeed": False})
    n = 20_000  # binomial std of the rate ≈ 0.003: a 0.015 band is 5 std
    assert np.mean([domain.confidence_model.confidence(ok, rng) for _ in range(n)]) == pytest.approx(0.8, abs=0.015)
    assert np.mean([domain.confidence_model.confidence(bad, rng) for _ in range(n)]) == pytest.approx(0.25, abs=0.015)


@pytest.mark.parametrize("over, message", [
    ({"plan": ["a", "c"]}, "plan names unknown skills ['c']"),
    ({"p_success": {"a": 0.5}}, "p_success misses skills ['b']"),
    ({"queries": {"q": {"q_d": 1, "q_rd": 1, "impact": 0.5, "assists": ["z"]}}}, "assists unknown skills ['z']"),
    ({"confidence": {"model": "psychic"}}, "noisy_binary"),
])
def test_declaration_errors_name_the_problem(tmp_path, over, message):
    import yaml

    options = _options().model_dump() | over
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({"domain": {"name": "yaml", "options": options}}))
    with pytest.raises(ConfigError) as err:
        build_session(load_run_config(path), str(path))
    text = str(err.value)
    assert str(path) in text and "domain.options" in text and message in text
