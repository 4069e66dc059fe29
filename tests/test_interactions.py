"""Interaction types (empc_core/interactions.py): form and effect, the one schema, content per
type's name, the checks of a plan revision and of a type with no content. (The former names:
tests/test_compat.py.)"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from empc_core.config import parse_run_config
from empc_core.contract import check_revision
from empc_core.domain import (FORMS, Attempt, Domain, InteractionType, PlanRevision, QueryRequest, Skill,
                              SkillLibrary, TaskStep, content)
from empc_core.errors import ConfigError, PluginContractError
from empc_core.interactions import InteractionSpec
from empc_core.runner import build_session


def test_the_effect_follows_from_assists_and_engagement_only_is_exactly_the_fake_question():
    assist = InteractionType("draw", 2, 2, 1.0, {"poke"}, "points")
    fake = InteractionType("shape", 1, 1, 0.5)
    plan = InteractionType("which", 1, 1, 0.6, form="choice", effect="plan")
    said = InteractionType("say", 0.2, 0.2, 0.2, form="explanation")
    assert [q.effect for q in (assist, fake, plan, said)] == ["assist", "none", "plan", "none"]
    assert [q.engagement_only for q in (assist, fake, plan, said)] == [False, True, False, False]
    assert [q.transparent for q in (assist, fake, plan, said)] == [True, False, True, True]
    assert [q.unforced for q in (assist, fake, plan, said)] == [False, True, True, True]
    assert [q.changes_task for q in (assist, fake, plan, said)] == [False, False, True, False]
    assert not said.asks and fake.asks
    assert FORMS == ("choice", "points", "yes_no", "explanation")
    assert dataclasses.replace(plan, impact=0.3) == InteractionType("which", 1, 1, 0.3, form="choice", effect="plan")


@pytest.mark.parametrize("kwargs,message", [
    ({"effect": "assist"}, "effect 'assist' needs the skills it assists"),
    ({"assists": {"poke"}, "effect": "plan"}, "assists ['poke'] but has effect 'plan'"),
    ({"form": "explanation", "effect": "plan"}, "an explanation asks nothing, so its effect is 'none', not 'plan'"),
    ({"form": "drawing"}, "form 'drawing' is not one of ['choice', 'points', 'yes_no', 'explanation']"),
    ({"effect": "maybe"}, "effect 'maybe' is not one of ['assist', 'plan', 'parameter', 'none']"),
])
def test_an_inconsistent_declaration_is_refused_naming_the_type(kwargs, message):
    with pytest.raises(ConfigError, match=r"^interaction type 'x': " + message.replace("[", r"\[").replace("(", r"\(")):
        InteractionType("x", 1, 1, 0.5, **kwargs)


def test_the_one_schema():
    old = InteractionSpec.model_validate({"q_d": 1, "q_rd": 1, "impact": 0.5, "form": "points",
                                          "assists": ["poke"]})
    new = InteractionSpec.model_validate({"q_d": 1, "q_rd": 1, "impact": 0.5, "form": "explanation"})
    assert old.interaction("a") == InteractionType("a", 1, 1, 0.5, {"poke"}, "points", "assist")
    assert new.interaction("b").effect == "none" and not new.interaction("b").asks
    with pytest.raises(ValueError, match="effect 'assist' needs the skills it assists"):
        InteractionSpec.model_validate({"q_d": 1, "q_rd": 1, "impact": 0.5, "effect": "assist"})


class Two(Domain):
    """Two interaction types of one form, each with its own content."""

    name = "two"

    def __init__(self):
        self.skills = SkillLibrary([Skill("poke")])

    @content("colour")
    def _colour(self, q, attempt):
        return QueryRequest(q, attempt.step, attempt.index, "What colour?", options=["red", "blue"], truth="red")

    @content("next")
    def _next(self, q, attempt):
        return QueryRequest(q, attempt.step, attempt.index, "Which next?", options=["a", "b"], truth="a")

    def task_plan(self, rng): ...

    def prepare_attempt(self, step, index, rng): ...

    def execute(self, attempt, answer, rng): ...


def test_content_is_chosen_by_the_types_name_never_by_its_form():
    d = Two()
    attempt = Attempt(TaskStep(1, "poke"), 0)
    colour, nxt = InteractionType("colour", 1, 1, 0.5), InteractionType("next", 1, 1, 0.5, effect="plan")
    assert d.interaction_request(colour, attempt).prompt == "What colour?"
    assert d.interaction_request(nxt, attempt).options == ["a", "b"]
    assert d.content_names() == ["colour", "next"] and d.gives_content("other") is False
    with pytest.raises(PluginContractError, match=r"domain 'two' gives no content for interaction type 'other'; "
                                                  r"it gives content for \['colour', 'next'\]"):
        d.query_request(InteractionType("other", 1, 1, 0.5), attempt)
    d.add_content("other", lambda q, a: QueryRequest(q, a.step, a.index, "given"))
    assert d.interaction_request(InteractionType("other", 1, 1, 0.5), attempt).prompt == "given"


def test_a_domain_that_overrides_query_request_still_works_and_is_warned_once():
    class Old(Two):
        def query_request(self, query, attempt):
            return QueryRequest(query, attempt.step, attempt.index, "old")

    d, attempt = Old(), Attempt(TaskStep(1, "poke"), 0)
    with pytest.warns(FutureWarning, match=r"Old.query_request gives content for interaction type 'other': "
                                           r"Domain.query_request \(overridden\) is deprecated"):
        assert d.interaction_request(InteractionType("other", 1, 1, 0.5), attempt).prompt == "old"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        d.interaction_request(InteractionType("other", 1, 1, 0.5), attempt)  # once per class
    assert d.interaction_request(InteractionType("colour", 1, 1, 0.5), attempt).prompt == "What colour?"
    assert d.gives_content("other") is None  # (the old path cannot be told before asking)


def _steps(*targets):
    return tuple(TaskStep(i + 2, "poke", t) for i, t in enumerate(targets))


@pytest.mark.parametrize("steps,message", [
    (_steps("a", "b"), r"indices \[2, 3\]; they must be the remaining steps' \[2, 3, 4\]"),
    (_steps("b", "a", "c"), r"the current step 2 is under way \(poke 'a'\); the revision made it poke 'b'"),
])
def test_a_revision_keeps_the_plans_length_and_the_step_under_way(steps, message):
    remaining = _steps("a", "b", "c")
    plan = InteractionType("next", 1, 1, 0.5, effect="plan")
    with pytest.raises(PluginContractError, match=r"^two: on_answer for 'next'" + r".*" + message):
        check_revision(PlanRevision(steps), plan, remaining, SkillLibrary([Skill("poke")]), "two")
    ok = PlanRevision((remaining[0], TaskStep(3, "poke", "c"), TaskStep(4, "poke", "b")))
    assert check_revision(ok, plan, remaining, SkillLibrary([Skill("poke")]), "two") is ok


def test_a_feeding_query_declared_without_content_is_refused_at_load():
    # the bug of issue 22: declared in a config, "Which item next?" was shown with the shapes
    cfg = parse_run_config({"domain": {"name": "feeding", "options": {"queries": {
        "which_item": {"q_d": 1, "q_rd": 1, "impact": 0.5, "form": "choice"}}}}})
    with pytest.raises(ConfigError, match=r"run.yaml: domain 'feeding' \(plugin 'feeding'\): the domain gives no "
                                          r"content for interaction type 'which_item'; it gives content for "
                                          r"\['bite_size', 'draw_points', 'explain_next', 'shape_mcq', 'which_next'\]"):
        build_session(cfg, "run.yaml")


def test_a_yaml_domain_shows_each_types_own_content_and_cannot_revise_its_plan():
    base = {"name": "yaml", "options": {
        "skills": {"poke": "poke"}, "confidence": {"model": "oracle"}, "p_success": 0.5, "p_assisted": 1.0,
        "plan": ["poke"], "queries": {
            "where": {"q_d": 2, "q_rd": 2, "impact": 1.0, "assists": ["poke"], "form": "points"},
            "colour": {"q_d": 1, "q_rd": 1, "impact": 0.5, "options": ["red", "blue"], "prompt": "Colour?"},
            "which": {"q_d": 1, "q_rd": 1, "impact": 0.5, "options": ["this", "that"], "prompt": "Which next?"},
            "say": {"q_d": 0.1, "q_rd": 0.1, "impact": 0.1, "form": "explanation", "prompt": "Poking now"}}}}
    session = build_session(parse_run_config({"domain": base, "task": {"steps": 2}}))
    attempt = Attempt(TaskStep(1, "poke", "poke_1"), 0, latent={"would_succeed": True})
    shown = {q.name: session.domain.interaction_request(q, attempt) for q in session.domain.queries}
    assert shown["colour"].options == ["red", "blue"] and shown["which"].options == ["this", "that"]
    assert shown["which"].prompt == "Which next?" and shown["say"].prompt == "Poking now"
    base["options"]["queries"]["which"]["effect"] = "plan"
    with pytest.raises(ConfigError, match=r"query 'which' has effect 'plan': a YAML domain cannot revise its plan"):
        build_session(parse_run_config({"domain": base}))


def test_an_explanation_is_heard_by_the_simulated_user_without_a_draw():
    from empc_core.responders import SimulatedUser, SimulatedUserOptions

    user = SimulatedUser(SimulatedUserOptions(response_time_s=5.0))
    state = user.rng.bit_generator.state
    said = InteractionType("say", 0.2, 0.2, 0.2, form="explanation")
    answer = user.ask(QueryRequest(said, TaskStep(1, "poke"), 0, "Poking now"))
    assert (answer.value, answer.response_time_s, answer.correct) == (None, 0.0, None)
    assert user.rng.bit_generator.state == state
    assert np.isfinite(answer.response_time_s)
