"""Every former name, listed in empc_core/compat.py: the plugin API's keep working and warn until
the removal version; the others are refused, naming the name to use."""

from __future__ import annotations

import importlib
import sys
import warnings
from pathlib import Path

import pytest
import yaml

from empc_core import compat
from empc_core.cli import main
from empc_core.config import parse_run_config
from empc_core.domain import Attempt, Domain, QueryRequest, Skill, SkillLibrary, TaskStep, content
from empc_core.errors import ConfigError, RegistryError
from empc_core.interactions import FORMS, Form, InteractionSpec, InteractionType
from empc_core.models import OpenLoopEngagement
from empc_core.plugins import load_robot
from empc_core.runner import build_session
from empc_core.session import Session, UserTargets

ROOT = Path(__file__).resolve().parents[1]
FEEDING = {"domain": {"name": "feeding", "options": {"p_success": 0.7}},
           "user": {"impacts": {"draw_points": 1.0, "shape_mcq": 0.5}}}


def _session():
    return build_session(parse_run_config(FEEDING))


def _rebuilt(s, **kwargs):
    return Session(s.domain, s.policy, s.responder, s.task, s.user, s.engagement_params, s.workload_model, **kwargs)


class _Overrides(Domain):
    name = "overrides"

    def __init__(self):
        self.skills = SkillLibrary([Skill("poke")])

    def query_request(self, query, attempt):
        return QueryRequest(query, attempt.step, attempt.index, "the old way")

    def task_plan(self, rng):
        return []

    def prepare_attempt(self, step, index, rng):
        raise NotImplementedError  # never called here

    def execute(self, attempt, answer, rng):
        raise NotImplementedError  # never called here


def _use_query_request():
    attempt = Attempt(TaskStep(1, "poke"), 0)
    return _Overrides().interaction_request(InteractionType("any", 1, 1, 0.5), attempt).prompt == "the old way"


def _use_user_profile_attribute():
    s = _session()
    s.user_profile = {"estimator": "x"}
    return s.estimator_state == {"estimator": "x"}


#: How a plugin written against the earlier docs uses each former name, and that it still does
#: what the new name does.
USES = {
    "empc_core.domain.QueryType": lambda: importlib.import_module("empc_core.domain").QueryType is InteractionType,
    "empc_core.domain.AnswerKind": lambda: importlib.import_module("empc_core.domain").AnswerKind is Form,
    "empc_core.domain.ANSWER_KINDS": lambda: importlib.import_module("empc_core.domain").ANSWER_KINDS == FORMS,
    "empc_core.robots.load_robot": lambda: importlib.import_module("empc_core.robots").load_robot("kinova_gen3").dof
    == load_robot("kinova_gen3").dof == 7,
    "InteractionType(answer_kind=...)": lambda: InteractionType("q", 1, 1, 0.5, answer_kind="yes_no").form == "yes_no",
    "InteractionType.answer_kind": lambda: InteractionType("q", 1, 1, 0.5, form="points").answer_kind == "points",
    "Domain.query_request (overridden)": _use_query_request,
    "answer_kind: (an interaction type's key in a domain's options or YAML)": lambda: InteractionSpec.model_validate(
        {"q_d": 1, "q_rd": 1, "impact": 0.5, "answer_kind": "points", "assists": ["poke"]}).form == "points",
    "empc_core.session.UserProfile": lambda: importlib.import_module("empc_core.session").UserProfile is UserTargets,
    "Session(engagement_estimator=f)": lambda: (
        [r.__dict__ for r in _rebuilt(_session(), engagement_estimator=OpenLoopEngagement).run(seed=4).steps]
        == [r.__dict__ for r in _session().run(seed=4).steps]),
    "Session(user_profile=...)": lambda: _rebuilt(_session(), user_profile={"estimator": "y"}).estimator_state
    == {"estimator": "y"},
    "Session.user_profile": _use_user_profile_attribute,
}


def test_the_list_of_former_names():
    assert [e.old for e in compat.OLD_NAMES] == list(USES)
    assert compat.REMOVAL == "1.0.0" and all(e.since == "0.1.0" for e in compat.OLD_NAMES)


@pytest.mark.parametrize("entry", compat.OLD_NAMES, ids=lambda e: e.old)
def test_a_former_name_of_the_plugin_api_works_and_warns(entry):
    if entry.old == "Domain.query_request (overridden)":
        from empc_core import domain

        domain._WARNED.discard(_Overrides)
    with pytest.warns(FutureWarning) as caught:
        assert USES[entry.old]()
    said = [str(w.message) for w in caught if issubclass(w.category, FutureWarning)]
    assert any(entry.message in m for m in said), said
    assert any(f"goes in {compat.REMOVAL}: use {entry.new}" in m for m in said)


def test_the_new_names_do_not_warn():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert InteractionType("q", 1, 1, 0.5, form="yes_no").form == "yes_no"
        assert InteractionSpec.model_validate({"q_d": 1, "q_rd": 1, "impact": 0.5, "form": "choice"}).form == "choice"
        from empc_core.domain import InteractionType as same  # noqa: F401

        assert same is InteractionType


def test_a_former_key_and_its_new_name_that_differ_are_refused():
    with pytest.warns(FutureWarning), pytest.raises(ValueError, match=r"form 'choice' and answer_kind 'points' "
                                                                      r"\(its former name\) differ"):
        InteractionSpec.model_validate({"q_d": 1, "q_rd": 1, "impact": 0.5, "form": "choice", "answer_kind": "points"})


def test_a_users_former_key_replaces_a_packaged_new_one():
    """A config that overrides a query's ``answer_kind`` keeps working now that the packaged
    defaults say ``form`` (each side is renamed before the merge)."""
    with pytest.warns(FutureWarning, match="answer_kind"):
        cfg = parse_run_config({**FEEDING, "domain": {"name": "feeding", "options": {
            "queries": {"draw_points": {"answer_kind": "yes_no"}}}}})
        session = build_session(cfg)
    assert session.domain.queries.get("draw_points").form == "yes_no"


def test_an_unknown_attribute_is_still_an_attribute_error():
    import empc_core.domain as domain

    with pytest.raises(AttributeError, match="module 'empc_core.domain' has no attribute 'Nope'"):
        domain.Nope  # noqa: B018


def test_the_bundled_yaml_and_the_project_use_only_the_new_names():
    offences = []
    for path in [*ROOT.glob("configs/*.yaml"), *ROOT.glob("plugins/*/empc_*/*.yaml"),
                 *ROOT.glob("empc_core/defaults/*.yaml")]:
        if "answer_kind" in path.read_text(encoding="utf-8"):
            offences.append(str(path.relative_to(ROOT)))
    for path in [*ROOT.glob("empc_core/**/*.py"), *ROOT.glob("plugins/*/empc_*/**/*.py")]:
        text = path.read_text(encoding="utf-8")
        if path.name != "compat.py" and any(w in text for w in ("QueryType(", "import QueryType", "ANSWER_KINDS",
                                                                "AnswerKind", "QueryOptions")):
            offences.append(str(path.relative_to(ROOT)))
    assert not offences


@pytest.mark.parametrize("entry", [e for e in compat.REMOVED if e.kind == "module"], ids=lambda e: e.old)
def test_a_removed_module_is_refused_naming_its_new_place(entry):
    sys.modules.pop(entry.old, None)
    with pytest.raises(ModuleNotFoundError, match=f"^{entry.old} was removed in {entry.since}: use "):
        importlib.import_module(entry.old)
    new = entry.new.split(" ")[0]
    importlib.import_module(new)  # the new place exists


@pytest.mark.parametrize(("old", "words"), [
    ("--user-profile", ["run", "configs/feeding.yaml"]),
    ("--study", ["compare", "configs/feeding.yaml", "--out", "out/x"]),
])
def test_a_removed_option_is_refused_naming_the_new_one(capsys, old, words):
    with pytest.raises(SystemExit) as stop:
        main([*words, old, "me.json"])
    assert stop.value.code == 2
    new = compat.removed(old, "option").new
    assert f"error: {old} was removed in 0.2.0: use {new}" in capsys.readouterr().err


def test_a_removed_estimator_name_is_refused_naming_the_new_one():
    with pytest.raises(ConfigError, match=r"run.yaml: estimator.name: unknown estimator 'oracle' \(oracle was removed "
                                          r"in 0.2.0: use true_state\); registered estimators: "):
        build_session(parse_run_config({**FEEDING, "estimator": {"name": "oracle"}}, "run.yaml"), "run.yaml")
    from empc_core.plugins import get_registry

    with pytest.raises(RegistryError, match="use true_state"):
        get_registry().get("estimator", "oracle")


TINY = {  # a robustness config small enough to load (tests/test_robustness.py runs one)
    "base": {"domain": {"name": "feeding"}, "task": {"steps": 4}},
    "factors": [1.0], "g_des": [0.5], "rollouts": 2, "sessions": 2,
    "estimators": ["open_loop", "true_state"], "interval": 0.9,
    "targets": {"true_state_share": 0.9, "alpha": 0.05, "no_harm": 0.01, "coverage": [0.85, 0.95]},
}


def test_the_removed_robustness_keys_are_refused_naming_the_new_ones(tmp_path):
    from empc_core.experiments.robustness import load_robustness_config

    path = tmp_path / "old.yaml"
    path.write_text(yaml.safe_dump(TINY))
    assert load_robustness_config(path).targets.true_state_share == 0.9
    path.write_text(yaml.safe_dump({**TINY, "targets": {**TINY["targets"], "oracle_share": 0.8}}))
    with pytest.raises(ConfigError, match=r"old.yaml: targets.*targets.oracle_share was removed in 0.2.0: use "
                                          r"targets.true_state_share"):
        load_robustness_config(path)
    path.write_text(yaml.safe_dump({**TINY, "estimators": ["open_loop", "oracle"]}))
    with pytest.raises(ConfigError, match=r"old.yaml: estimators.*estimator oracle was removed in 0.2.0: use true_state"):
        load_robustness_config(path)


def test_a_packaged_former_key_is_replaced_by_a_users_new_one():
    """A plugin whose packaged defaults still say ``answer_kind`` keeps working, and the user's
    ``form`` replaces it."""
    from empc_core.defaults import DefaultedOptions

    class Options(DefaultedOptions):
        queries: dict[str, InteractionSpec]

        @classmethod
        def defaults(cls):
            return {"queries": {"q": {"q_d": 1, "q_rd": 1, "impact": 0.5, "answer_kind": "points", "assists": ["a"]}}}

    with pytest.warns(FutureWarning, match="answer_kind"):
        assert Options.model_validate({}).queries["q"].form == "points"
    with pytest.warns(FutureWarning, match="answer_kind"):
        assert Options.model_validate({"queries": {"q": {"form": "choice"}}}).queries["q"].form == "choice"
