"""The task-success constraint (paper eq. 6, docs/model.md) at its boundaries: ``C ≤ τ_c`` with
``C`` exactly ``τ_c``, just below and just above, for ``τ_r = 0, 1, 2``, at the current step
(retries used up: ``r = τ_r``) and at future steps (reached at their first attempt, so forced
only when ``τ_r = 0``), and a session whose confidence model predicts (``predict``)."""

from __future__ import annotations

import math

import pytest

from empc_core.config import parse_run_config
from empc_core.control.empc import EMPC
from empc_core.control.policy import DecisionState
from empc_core.domain import (Attempt, AttemptResult, ConfidenceModel, Domain, InteractionType, QueryRequest,
                              QuerySet, Skill, SkillLibrary, TaskPlan, TaskStep, content)
from empc_core.plugins import get_registry
from empc_core.runner import build_session
from empc_core.testing import decision_state

TAU_C = 0.5
BELOW, ABOVE = math.nextafter(TAU_C, 0.0), math.nextafter(TAU_C, 1.0)
QUERIES = QuerySet([
    InteractionType("chat", 1.0, 1.0, 0.5),                                    # engagement-only
    InteractionType("show", 2.0, 2.0, 1.0, frozenset({"a", "b"}), "points"),  # assists every skill
])


def rule(c, attempt, tau_r):
    """eq. 6 as docs/model.md states it, written out independently of the code."""
    return c is not None and c <= TAU_C and attempt == tau_r


def state(**kw) -> DecisionState:
    return decision_state(**({"queries": QUERIES, "skills": ["a", "b", "a", "b"], "T": 4,
                              "predicted_confidence": [None] * 3, "g_des": 0.0, "tau_c": TAU_C} | kw))


def empc() -> EMPC:
    return get_registry().create("policy", "empc", {"horizon": 5, "lambda_w": 100.0, "cache_size": 0})


CONFIDENCES = [BELOW, TAU_C, ABOVE, 0.0, 1.0]


@pytest.mark.parametrize("tau_r", [0, 1, 2])
@pytest.mark.parametrize("c", CONFIDENCES)
def test_the_current_step_is_forced_iff_c_at_most_tau_c_and_no_retry_is_left(c, tau_r):
    for attempt in range(tau_r + 1):
        s = state(confidence=c, attempt=attempt, tau_r=tau_r)
        expected = rule(c, attempt, tau_r)
        assert s.forced == expected, (c, attempt, tau_r)
        problem, actions = empc().problem(s)
        # forced: only the assistive query; else everything (no query, chat, show)
        assert problem.allowed[0].tolist() == ([False, False, True] if expected else [True, True, True])
        d = empc().decide(s)
        # g_des = 0: unforced, E-MPC never asks (any query raises g above 0)
        assert d.forced == expected
        assert (None if d.query is None else d.query.name) == ("show" if expected else None)


@pytest.mark.parametrize("tau_r", [0, 1, 2])
@pytest.mark.parametrize("c", CONFIDENCES)
@pytest.mark.parametrize("l", [1, 2, 3])
def test_a_future_step_is_forced_iff_its_prediction_is_at_most_tau_c_and_tau_r_is_zero(c, tau_r, l):
    predicted = [None, None, None]
    predicted[l - 1] = c
    s = state(predicted_confidence=predicted, tau_r=tau_r)
    assert not s.forced  # the current step's confidence is 1
    expected = rule(c, 0, tau_r)
    problem, _ = empc().problem(s)
    for m in range(4):
        want = expected and m == l
        assert problem.allowed[m].tolist() == ([False, False, True] if want else [True, True, True]), (m, c, tau_r)
    d = empc().decide(s)
    assert not d.forced
    planned = d.explanation["planned"]
    if expected:
        # the forced step asks the assistive query (earlier steps may ask too: with g_des = 0 a
        # query just before shortens the decay gap and so lowers g at the forced step)
        assert planned[l] == "show"
    else:
        assert planned == [None] * 4  # g_des = 0 and nothing forced: never ask


def test_no_prediction_never_forces_a_future_step():
    for tau_r in (0, 1, 2):
        problem, _ = empc().problem(state(tau_r=tau_r))
        assert problem.allowed.all()


def test_a_forced_future_step_with_no_assistive_query_is_infeasible():
    from empc_core.errors import InfeasibleProblemError

    queries = QuerySet([InteractionType("chat", 1.0, 1.0, 0.5), InteractionType("show", 2.0, 2.0, 1.0, frozenset({"a"}), "points")])
    with pytest.raises(InfeasibleProblemError, match="step 2: skill 'b'"):
        empc().problem(state(queries=queries, predicted_confidence=[0.0, None, None], tau_r=0))


# ---------------------------------------------------------------- a session with predictions


class Predicting(ConfidenceModel):
    """Confidence 1 at every attempt; predicts ``PREDICTED[t]`` for step ``t``."""

    def __init__(self, predicted):
        self.predicted = predicted
        self.asked = []

    def confidence(self, attempt, rng):
        return 1.0

    def predict(self, step):
        self.asked.append(step.index)
        return self.predicted[step.index]


class Steps(Domain):
    """Every attempt succeeds; steps alternate skills a, b."""

    name = "steps"

    def __init__(self, steps, predicted):
        self.steps = steps
        self.skills = SkillLibrary([Skill("a"), Skill("b")])
        self.queries = QuerySet(list(QUERIES), self.skills)
        self.confidence_model = Predicting(predicted)

    def task_plan(self, rng):
        return TaskPlan([TaskStep(t, "ab"[(t - 1) % 2]) for t in range(1, self.steps + 1)], self.skills)

    def prepare_attempt(self, step, index, rng):
        return Attempt(step, index)

    @content("chat", "show")
    def _ask(self, query, attempt):
        return QueryRequest(query, attempt.step, attempt.index, "?", options=["x", "y"], truth="x")

    def execute(self, attempt, answer, rng):
        return AttemptResult(True, used_answer=answer is not None)


class Spy:
    def __init__(self, inner):
        self.inner, self.name, self.states, self.decisions = inner, inner.name, [], []

    def reset(self, seed=None):
        self.inner.reset(seed)

    def decide(self, s):
        d = self.inner.decide(s)
        self.states.append(s)
        self.decisions.append(d)
        return d


class Quiet:
    def on_event(self, event):
        pass

    def close(self):
        pass


def predicting_session(predicted, tau_r=0, steps=6):
    cfg = parse_run_config({"domain": {"name": "yaml", "options": {
        "skills": {"a": "", "b": ""}, "queries": {"q": {"q_d": 1, "q_rd": 1, "impact": 0.5, "options": ["x", "y"]}},
        "confidence": {"model": "oracle"}, "p_success": 1.0, "p_assisted": 1.0, "plan": ["a"]}},
        "task": {"steps": steps, "max_retries": tau_r, "tau_c": TAU_C}, "user": {"g_des": 0.0}})
    session = build_session(cfg)
    session.domain = Steps(steps, predicted)
    session.queries = session.domain.queries
    session.policy = Spy(session.policy)
    session.observers.append(Quiet())  # someone watches: decisions carry their explanation
    return session


def test_each_decision_sees_the_predictions_of_the_steps_after_it():
    predicted = {1: 0.9, 2: 0.8, 3: 0.7, 4: 0.6, 5: 0.55, 6: 0.51}  # distinct, none forces
    session = predicting_session(predicted)
    result = session.run(0)
    assert sorted(session.domain.confidence_model.asked) == [1, 2, 3, 4, 5, 6]
    states = session.policy.states
    assert [s.t for s in states] == [1, 2, 3, 4, 5, 6]
    for s in states:
        assert list(s.predicted_confidence) == [predicted[k] for k in range(s.t + 1, 7)], s.t
    assert all(not r.queries for r in result.steps)


@pytest.mark.parametrize("tau_r, forced", [(0, True), (1, False)])
def test_a_predicted_low_confidence_is_planned_for_from_the_steps_before(tau_r, forced):
    # step 4 is predicted at exactly τ_c: with τ_r = 0 every plan that reaches step 4 asks there
    predicted = {1: 0.9, 2: 0.9, 3: 0.9, 4: TAU_C, 5: 0.9, 6: 0.9}
    session = predicting_session(predicted, tau_r=tau_r)
    session.run(0)
    for s, d in zip(session.policy.states, session.policy.decisions):
        if s.t < 4:
            assert d.explanation["planned"][4 - s.t] == ("show" if forced else None), s.t
        assert not d.forced  # the current confidence is always 1


def test_each_future_step_offers_what_its_own_skill_allows():
    # "show" assists only a; "tell" only b: at a b step "show" is not feasible, and the reverse
    queries = QuerySet([InteractionType("chat", 1.0, 1.0, 0.5),
                        InteractionType("show", 2.0, 2.0, 1.0, frozenset({"a"}), "points"),
                        InteractionType("tell", 1.0, 1.0, 0.5, frozenset({"b"}), "yes_no")])
    s = state(t=2, T=6, skills=["a", "a", "b", "b", "a", "b"], queries=queries, predicted_confidence=[None] * 4)
    problem, actions = empc().problem(s)
    assert [None if q is None else q.name for q in actions] == [None, "chat", "show", "tell"]
    # steps 2..6 have skills a, b, b, a, b
    assert problem.allowed.tolist() == [[True, True, True, False], [True, True, False, True],
                                        [True, True, False, True], [True, True, True, False],
                                        [True, True, False, True]]
    # forced at step 4 (a b step, predicted 0): only "tell"
    s = state(t=2, T=6, skills=["a", "a", "b", "b", "a", "b"], queries=queries,
              predicted_confidence=[None, 0.0, None, None], tau_r=0)
    problem, _ = empc().problem(s)
    assert problem.allowed[2].tolist() == [False, False, False, True]


def test_feasible_is_for_the_skill_asked_about():
    queries = QuerySet([InteractionType("chat", 1.0, 1.0, 0.5), InteractionType("show", 2.0, 2.0, 1.0, frozenset({"a"}), "points")])
    s = state(skills=["a", "b", "a", "b"], queries=queries)
    assert [q.name for q in s.feasible()] == ["chat", "show"]  # the current skill, a
    assert [q.name for q in s.feasible("b")] == ["chat"]
    assert [q.name for q in s.task_assistive("b")] == [] and [q.name for q in s.task_assistive()] == ["show"]
