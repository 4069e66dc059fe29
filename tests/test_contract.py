"""A domain plugin's mistakes are reported at the session boundary, naming the domain, the
plugin, the method and what was wrong."""

from __future__ import annotations

import math

import numpy as np
import pytest

from empc_core.config import parse_run_config
from empc_core.domain import (
    Attempt,
    AttemptResult,
    ConfidenceModel,
    Domain,
    QueryRequest,
    QuerySet,
    InteractionType,
    Skill,
    SkillLibrary,
    TaskPlan,
    TaskStep,
)
from empc_core.errors import PluginContractError
from empc_core.plugins import get_registry, reset_registry
from empc_core.runner import build_session

FLAWS: dict[str, object] = {}


class Confidence(ConfidenceModel):
    def confidence(self, attempt, rng):
        return FLAWS.get("confidence", 0.0)

    def predict(self, step):
        return FLAWS.get("predict")


class Flawed(Domain):
    """One skill, one task-assistive choice query; ``FLAWS`` injects one mistake."""

    name = "flawed"

    def __init__(self, options, context):
        self.skills = SkillLibrary([Skill("poke")])
        self.queries = QuerySet([InteractionType("which", 1, 1, 1.0, frozenset({"poke"}), "choice")], self.skills)
        self.confidence_model = Confidence()
        self.steps = context.steps

    def task_plan(self, rng):
        if "plan" in FLAWS:
            return FLAWS["plan"]
        return TaskPlan([TaskStep(t, "poke", f"item_{t}") for t in range(1, self.steps + 1)], self.skills)

    def prepare_attempt(self, step, index, rng):
        return FLAWS.get("attempt", Attempt(step, index))

    def query_request(self, query, attempt):
        if "request" in FLAWS:
            return FLAWS["request"]
        return QueryRequest(query, attempt.step, attempt.index, "Which?", options=["a", "b"],
                            image=FLAWS.get("image"), truth=FLAWS.get("truth", "a"))

    def execute(self, attempt, answer, rng):
        return FLAWS.get("result", AttemptResult(answer is not None, used_answer=answer is not None))


@pytest.fixture
def run():
    get_registry().add("domain", "flawed", Flawed, "acme-robots")

    def go(**flaws):
        FLAWS.clear()
        FLAWS.update(flaws)
        cfg = parse_run_config({"domain": {"name": "flawed"}, "task": {"steps": 2, "max_retries": 0}})
        return build_session(cfg).run()

    yield go
    FLAWS.clear()
    reset_registry()


def test_a_faultless_domain_runs(run):
    assert run().metrics.skill_success == 1.0


@pytest.mark.parametrize("value", [math.nan, 1.4, -1.0, None, "0.5", True, math.inf])
def test_a_confidence_outside_0_1_is_refused(run, value):
    with pytest.raises(PluginContractError) as err:
        run(confidence=value)
    assert str(err.value) == (f"domain 'flawed' (plugin 'acme-robots'): confidence_model.confidence returned "
                              f"{value!r}; it must be a finite number in [0, 1] (1: sure to succeed)")


def test_a_prediction_must_be_none_or_in_0_1(run):
    with pytest.raises(PluginContractError, match=r"confidence_model.predict returned nan for step 1; it must be None"):
        run(predict=math.nan)
    assert run(predict=0.9).metrics.skill_success == 1.0


@pytest.mark.parametrize("flaw, message", [
    ({"result": None}, "execute returned NoneType; it must return an AttemptResult"),
    ({"result": True}, "execute returned bool; it must return an AttemptResult"),
    ({"request": "Which?"}, "query_request returned str for query 'which'; it must return a QueryRequest"),
    ({"attempt": None}, "prepare_attempt returned NoneType; it must return an Attempt"),
    ({"plan": []}, "task_plan returned list; it must return a TaskPlan"),
    ({"image": np.zeros((8, 8, 3))}, "image is an array of dtype float64 and shape (8, 8, 3); it must be a uint8"),
    ({"image": np.zeros((8, 8, 2), dtype=np.uint8)}, "shape (8, 8, 2); it must be a uint8 array (H, W, 3)"),
    ({"image": [[0, 1]]}, "query_request's image is list; it must be a uint8 array"),
    ({"truth": None}, "query_request gave no truth for query 'which'; the simulated user answers from"),
])
def test_each_classic_mistake_names_the_plugin_the_method_and_the_fix(run, flaw, message):
    with pytest.raises(PluginContractError) as err:
        run(**flaw)
    assert str(err.value).startswith("domain 'flawed' (plugin 'acme-robots'): ")
    assert message in str(err.value)


def test_empc_run_reports_a_contract_error_with_exit_1_and_keeps_the_log(run, tmp_path, capsys):
    from empc_core import cli

    config = tmp_path / "run.yaml"
    config.write_text("domain: {name: flawed}\ntask: {steps: 2, max_retries: 0}\n", encoding="utf-8")
    FLAWS.update(result=None)
    log = tmp_path / "run.jsonl"
    assert cli.main(["run", str(config), "--quiet", "--log", str(log)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: the run stopped: domain 'flawed' (plugin 'acme-robots'): execute returned NoneType")
    assert f"the session up to here is in {log}" in err and "Traceback" not in err
    assert '"event": "motion"' in log.read_text(encoding="utf-8")


def test_an_invalid_packaged_default_is_blamed_on_the_plugin_not_the_user(tmp_path, monkeypatch):
    from pydantic import Field

    from empc_core.defaults import DefaultedOptions, _parsed_package, package_yaml
    from empc_core.errors import ConfigError

    class Options(DefaultedOptions):
        speed: float = Field(gt=0)

        @classmethod
        def defaults(cls):
            return {"speed": -1.0}  # the plugin's own mistake

    def factory(options, context):
        return Flawed(options, context)

    factory.Options = Options
    get_registry().add("domain", "shipped", factory, "acme-robots")
    try:
        with pytest.raises(ConfigError) as err:
            build_session(parse_run_config({"domain": {"name": "shipped"}}))
        assert str(err.value).startswith("plugin 'acme-robots' (its packaged defaults, not your config: tell the "
                                         "plugin's authors): domain.options.speed: Input should be greater than 0")
        with pytest.raises(ConfigError) as err:  # the user's own bad value is the user's
            build_session(parse_run_config({"domain": {"name": "shipped", "options": {"speed": -2}}}), "run.yaml")
        assert str(err.value).startswith("run.yaml: domain.options.speed: Input should be greater than 0")
    finally:
        reset_registry()
    package = tmp_path / "acme_pkg"
    package.mkdir()
    (package / "__init__.py").write_text("", encoding="utf-8")
    (package / "defaults.yaml").write_text("speed: [1, 2\n", encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    _parsed_package.cache_clear()
    with pytest.raises(ConfigError, match=r"^acme_pkg/defaults.yaml \(a file the plugin ships, not your config"):
        package_yaml("acme_pkg")
