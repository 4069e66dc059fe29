"""The session loop (``paper-notes`` §5) event by event, on a scripted run whose every value is
worked out by hand: what each event says, what the policy is shown, what reaches the domain.

Written for the mutants of ``empc_core/session.py`` that the rest of the suite let live
(docs/testing.md, "Mutation testing"): each assertion pins a value a real bug would change."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest

from empc_core.control.policy import Decision, Policy
from empc_core.domain import (
    Answer,
    Attempt,
    AttemptResult,
    ConfidenceModel,
    Domain,
    NoAnswer,
    QueryRequest,
    QuerySet,
    InteractionType,
    Skill,
    SkillLibrary,
    TaskPlan,
    TaskStep,
)
from empc_core.models import EngagementParams, WorkloadModel
from empc_core.session import Session, TaskSettings, UserTargets
from empc_core.streams import KeyedStream
from empc_core.testing import EventRecorder

A = 0.5  # exp(-λ_g · seconds_per_step) with λ_g = ln 2 / 30 s and 30 s a step
KERNEL = [[0.03, 0.02], [0.02, 0.01]]  # H = 2 lags, q_d and q_rd weighed differently
BIAS = 0.01
IMAGE = np.zeros((4, 6, 3), dtype=np.uint8)  # H = 4, W = 6

# (t, attempt) -> what the script does
CONFIDENCE = {(1, 0): 0.9, (1, 1): 0.3, (2, 0): 0.5, (3, 0): 0.2, (3, 1): 0.5}
ASK = {(1, 0): "point", (1, 1): "chat", (2, 0): "chat", (3, 1): "point"}
SUCCESS = {(1, 0): False, (1, 1): True, (2, 0): True, (3, 0): False, (3, 1): False}
POINTS = Answer("point", {"points": [[1.0, 2.0]]}, "sim", response_time_s=2.0, correct=True, details={"shown": "big"})
CHAT = Answer("chat", "x", "sim", response_time_s=1.0, correct=True)


class Script(ConfidenceModel):
    def confidence(self, attempt, rng):
        return CONFIDENCE[(attempt.step.index, attempt.index)]

    def predict(self, step):
        return 0.1 * step.index


class Toy(Domain):
    """Skills ``a`` (assisted by ``point``) and ``b``; ``chat`` only engages. Keeps what it is given."""

    name = "toy"
    robot = "toy_arm"
    robot_home = (0.0, 1.5)

    def __init__(self):
        self.skills = SkillLibrary([Skill("a"), Skill("b")])
        self.queries = QuerySet([InteractionType("point", 2.0, 1.0, 1.0, frozenset({"a"}), "points"),
                                 InteractionType("chat", 1.0, 1.0, 0.5, frozenset(), "choice")], self.skills)
        self.confidence_model = Script()
        self.plan_draw = None
        self.world = {}
        self.answers = {}
        self.executed = {}
        self.press = {}
        self.control = None
        self.hooks = []

    def task_plan(self, rng):
        self.plan_draw = float(rng.random())
        return TaskPlan([TaskStep(1, "a", "t1"), TaskStep(2, "b", "t2"), TaskStep(3, "a", "t3")], self.skills)

    def prepare_attempt(self, step, index, rng):
        self.world[(step.index, index)] = float(rng.random())
        return Attempt(step, index)

    def query_request(self, query, attempt):
        if query.name == "point":
            return QueryRequest(query, attempt.step, attempt.index, "Where?", image=IMAGE, subject="the apple",
                                truth={"points": [[1.0, 2.0]]})
        return QueryRequest(query, attempt.step, attempt.index, "Which?", options=["x", "y"], truth="x")

    def execute(self, attempt, answer, rng):
        key = (attempt.step.index, attempt.index)
        self.answers[key] = answer
        self.executed[key] = float(rng.random())
        if key in self.press:  # someone presses while the arm moves
            for kind, source in self.press[key]:
                getattr(self.control, kind)(source)
        info = {"n": key[1]} if key == (1, 1) else {}
        return AttemptResult(SUCCESS[key], used_answer=answer is not None,
                             reason="" if SUCCESS[key] else f"miss {key[0]}", info=info)

    def on_stop(self, source):
        self.hooks.append(("stop", source))

    def on_continue(self, source):
        self.hooks.append(("continue", source))


class Scripted(Policy):
    name = "Scripted"

    def __init__(self):
        self.states = []
        self.seeds = []

    def reset(self, seed=None):
        self.seeds.append(seed)

    def decide(self, state):
        self.states.append(state)
        name = ASK.get((state.t, state.attempt))
        query = state.queries.get(name) if name else None
        return Decision(query, forced=state.forced, explanation={"why": "script"} if state.t == 2 else {})


class Responder:
    """Answers by script; presses Stop and Continue while the chat of step 2 is open."""

    def __init__(self):
        self.session = None
        self.requests = []
        self.resets = []

    def reset(self, seed):
        self.resets.append(seed)

    def ask(self, request):
        self.requests.append(request)
        key = (request.step.index, request.attempt)
        if key == (2, 0):
            self.session.control.stop("tablet")
            self.session.control.resume("monitor")
        return {(1, 0): POINTS, (1, 1): NoAnswer("lapsed", {"after_s": 5}), (2, 0): CHAT, (3, 1): None}[key]


def scripted(observe: bool = True):
    domain, policy, responder = Toy(), Scripted(), Responder()
    session = Session(domain, policy, responder, TaskSettings(3, 1, 0.5),
                      UserTargets(0.4, 0.5, {"chat": 0.6}, {3: 0.7}),
                      EngagementParams(math.log(2) / 30.0, 30.0, 0.2), WorkloadModel(np.array(KERNEL), BIAS),
                      observers=[EventRecorder()] if observe else [], seed=5)
    responder.session = session
    return session, domain, policy, responder


def _close(a, b):
    """``a == b`` with floats compared to 1e-12, recursively."""
    if isinstance(b, float):
        return isinstance(a, (int, float)) and not isinstance(a, bool) and a == pytest.approx(b, abs=1e-12)
    if isinstance(b, dict):
        return isinstance(a, dict) and a.keys() == b.keys() and all(_close(a[k], b[k]) for k in b)
    if isinstance(b, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(_close(x, y) for x, y in zip(a, b))
    return type(a) is type(b) and a == b


def _decision(t, r, skill, c, query, forced, g_des, g, w, **extra):
    return {"event": "decision", "t": t, "attempt": r, "skill": skill, "confidence": c, "query": query,
            "forced": forced, "g_des": g_des, "tau_w": 0.5, "engagement_before": g, "workload_before": w, **extra}


def _motion(t, r, skill, assisted):
    return {"event": "motion", "t": t, "attempt": r, "skill": skill, "target": f"t{t}", "assisted": assisted}


def _attempt(t, r, skill, success, assisted, **extra):
    return {"event": "attempt", "t": t, "attempt": r, "skill": skill, "target": f"t{t}", "success": success,
            "assisted": assisted, "reason": "" if success else f"miss {t}", **extra}


def _step(t, skill, attempts, success, queries, g, w, g_des):
    return {"event": "step_end", "t": t, "skill": skill, "target": f"t{t}", "attempts": attempts,
            "success": success, "queries": queries, "engagement": g, "workload": w, "g_des": g_des, "tau_w": 0.5}


# Worked by hand (a = 0.5, g_0 = 0.2; w = 0.01 + 0.03·q_d + 0.02·q_rd at lag 0, 0.02·q_d + 0.01·q_rd at lag 1):
#   step 1: g_now 0.2·a = 0.1, w 0.01; point answered (K 1): g = a·0.2 + (1 − a)·1 = 0.6, w = 0.01 + 0.06 + 0.02
#           = 0.09; the chat lapses (no engagement, no workload)
#   step 2: g_now 0.6·a = 0.3, w = 0.01 + 0.04 + 0.01 = 0.06; chat answered with this user's K 0.6:
#           g = a·0.6 + (1 − a)·0.6 = 0.6, w = 0.06 + 0.03 + 0.02 = 0.11
#   step 3: g_des 0.7 (scheduled); g_now = 0.3 at both attempts, w = 0.01 + 0.02 + 0.01 = 0.04 (the point of
#           step 1 is beyond H = 2); the point gets no answer
EXPECTED = [
    {"event": "session_start", "seed": 5, "domain": "toy", "policy": "Scripted", "T": 3, "g_des": 0.4, "tau_w": 0.5,
     "skills": ["a", "b", "a"], "targets": ["t1", "t2", "t3"], "queries": ["point", "chat"],
     "engagement_only": ["chat"], "interactions": {"point": {"form": "points", "effect": "assist"},
                                                    "chat": {"form": "choice", "effect": "none"}},
     "robot": "toy_arm", "robot_home": [0.0, 1.5]},
    _decision(1, 0, "a", 0.9, "point", False, 0.4, 0.1, 0.01),
    {"event": "query", "t": 1, "attempt": 0, "query": "point", "query_id": 1, "prompt": "Where?",
     "form": "points", "effect": "assist", "options": None, "task_assistive": True, "image_size": [6, 4], "subject": "the apple"},
    {"event": "answer", "t": 1, "attempt": 0, "query": "point", "query_id": 1, "answered": True, "source": "sim",
     "value": {"points": [[1.0, 2.0]]}, "response_time_s": 2.0, "correct": True, "details": {"shown": "big"}},
    _motion(1, 0, "a", True),
    _attempt(1, 0, "a", False, True),
    _decision(1, 1, "a", 0.3, "chat", True, 0.4, 0.6, 0.09),
    {"event": "query", "t": 1, "attempt": 1, "query": "chat", "query_id": 2, "prompt": "Which?",
     "form": "choice", "effect": "none", "options": ["x", "y"], "task_assistive": False},
    {"event": "answer", "t": 1, "attempt": 1, "query": "chat", "query_id": 2, "answered": False, "reason": "lapsed",
     "details": {"after_s": 5}},
    _motion(1, 1, "a", False),
    _attempt(1, 1, "a", True, False, info={"n": 1}),
    _step(1, "a", 2, True, ["point"], 0.6, 0.09, 0.4),
    _decision(2, 0, "b", 0.5, "chat", False, 0.4, 0.3, 0.06, explanation={"why": "script"}),
    {"event": "query", "t": 2, "attempt": 0, "query": "chat", "query_id": 3, "prompt": "Which?",
     "form": "choice", "effect": "none", "options": ["x", "y"], "task_assistive": False},
    {"event": "answer", "t": 2, "attempt": 0, "query": "chat", "query_id": 3, "answered": True, "source": "sim",
     "value": "x", "response_time_s": 1.0, "correct": True},
    {"event": "stop", "source": "tablet", "t": 2, "attempt": 0, "before": "motion"},
    {"event": "continue", "source": "monitor", "t": 2, "attempt": 0, "before": "motion"},
    _motion(2, 0, "b", False),
    _attempt(2, 0, "b", True, False),
    _step(2, "b", 1, True, ["chat"], 0.6, 0.11, 0.4),
    {"event": "g_des_change", "t": 3, "g_des": 0.7, "source": "schedule"},
    _decision(3, 0, "a", 0.2, None, False, 0.7, 0.3, 0.04),
    _motion(3, 0, "a", False),
    _attempt(3, 0, "a", False, False),
    _decision(3, 1, "a", 0.5, "point", True, 0.7, 0.3, 0.04),
    {"event": "query", "t": 3, "attempt": 1, "query": "point", "query_id": 4, "prompt": "Where?",
     "form": "points", "effect": "assist", "options": None, "task_assistive": True, "image_size": [6, 4], "subject": "the apple"},
    {"event": "answer", "t": 3, "attempt": 1, "query": "point", "query_id": 4, "answered": False},
    _motion(3, 1, "a", False),
    _attempt(3, 1, "a", False, False),
    _step(3, "a", 2, False, [], 0.3, 0.04, 0.7),
]
# engagement accuracy 1 − sqrt(mean(0.2², 0.2², 0.4²)) = 1 − sqrt(0.08); satisfaction (0.8 + 0.8 + 0) / 3
METRICS = {"skill_success": 2 / 3, "engagement_acc": 1.0 - math.sqrt(0.08), "workload_compliance": 1.0,
           "satisfaction": 1.6 / 3}


def test_every_event_of_a_scripted_run_is_the_one_worked_out_by_hand():
    session, domain, policy, responder = scripted()
    result = session.run()
    events = session.observers[0].events
    for e in events:
        if e["event"] in ("stop", "continue"):  # wall-clock stamps: present, then set aside
            assert isinstance(e.pop("at"), float)
            if e["event"] == "continue":
                assert e.pop("held_s") >= 0.0
    got = events[:-1]
    assert [e["event"] for e in got] == [e["event"] for e in EXPECTED]
    for i, (e, want) in enumerate(zip(got, EXPECTED)):
        assert _close(e, want), (i, e, want)
    assert _close(events[-1], {"event": "session_end", "metrics": METRICS})
    assert _close(result.metrics.as_dict(), METRICS)
    assert domain.hooks == [("stop", "tablet"), ("continue", "monitor")]


def test_the_records_and_arrays_are_the_step_ends():
    session, *_ = scripted(observe=False)
    result = session.run()
    steps = [e for e in EXPECTED if e["event"] == "step_end"]
    for record, want in zip(result.steps, steps):
        assert _close({**record.__dict__, "queries": list(record.queries)}, {k: v for k, v in want.items()
                                                                             if k != "event"})
    arrays = result.arrays()
    assert list(arrays) == ["engagement", "workload", "g_des", "tau_w", "success"]
    np.testing.assert_allclose(arrays["engagement"], [0.6, 0.6, 0.3], atol=1e-12)
    np.testing.assert_allclose(arrays["workload"], [0.09, 0.11, 0.04], atol=1e-12)
    np.testing.assert_array_equal(arrays["g_des"], [0.4, 0.4, 0.7])
    np.testing.assert_array_equal(arrays["tau_w"], [0.5, 0.5, 0.5])
    np.testing.assert_array_equal(arrays["success"], [True, True, False])
    assert _close(result.metrics.as_dict(), METRICS)  # without observers too


def test_only_an_answered_task_assistive_query_reaches_execute():
    session, domain, *_ = scripted()
    session.run()
    assert domain.answers == {(1, 0): POINTS, (1, 1): None, (2, 0): None, (3, 0): None, (3, 1): None}


def test_what_the_policy_is_shown_before_each_attempt():
    session, domain, policy, _ = scripted()
    session.run()
    states = policy.states
    assert [(s.t, s.attempt) for s in states] == list(CONFIDENCE)
    g_now = [0.1, 0.6, 0.3, 0.3, 0.3]
    w_now = [0.01, 0.09, 0.06, 0.04, 0.04]
    for s, (key, c), g, w in zip(states, CONFIDENCE.items(), g_now, w_now):
        assert s.T == 3 and list(s.skills) == ["a", "b", "a"] and s.confidence == c
        # the predictions of steps t+1..T
        assert list(s.predicted_confidence) == pytest.approx([0.1 * i for i in range(s.t + 1, 4)])
        assert s.tau_c == 0.5 and s.tau_r == 1 and s.tau_w == 0.5 and s.explain is True
        assert s.step_decay == pytest.approx(A)
        assert s.g_des == (0.7 if s.t == 3 else 0.4)
        assert s.g_now == pytest.approx(g) and s.workload_now == pytest.approx(w)
        assert s.queries.get("chat").impact == 0.6 and s.queries.get("point").impact == 1.0
        assert s.workload.kernel.tolist() == KERNEL and s.workload.bias == BIAS
    assert states[1].history.tolist() == [[2.0, 1.0], [0.0, 0.0]]
    assert states[3].history.tolist() == [[0.0, 0.0], [1.0, 1.0]]
    assert not any(s.explain for s in _run_unobserved_states())


def _run_unobserved_states():
    session, domain, policy, _ = scripted(observe=False)
    session.run()
    return policy.states


def test_the_random_streams_follow_the_seed_and_the_attempt():
    session, domain, policy, responder = scripted(observe=False)
    session.run()
    world = KeyedStream("world")
    assert domain.world == {key: float(world.stream(5, *key).random()) for key in CONFIDENCE}
    assert domain.plan_draw == float(KeyedStream("plan").stream(5).random())
    assert policy.seeds == [5] and responder.resets == [world.seed_for(5, -1) >> 64]
    session.run(seed=8)
    assert session.seed == 8 and policy.seeds == [5, 8]
    assert responder.resets[-1] == world.seed_for(8, -1) >> 64
    assert domain.plan_draw == float(KeyedStream("plan").stream(8).random())


def test_the_policy_stream_is_the_runs_own():
    seen = []

    class Draws(Scripted):
        def decide(self, state):
            seen.append(float(state.rng.random()))
            return super().decide(state)

    for seed in (5, 6):
        domain = Toy()
        responder = Responder()
        session = Session(domain, Draws(), responder, TaskSettings(3, 1, 0.5), UserTargets(0.4, 0.5, {"chat": 0.6}),
                          EngagementParams(math.log(2) / 30.0, 30.0, 0.2), WorkloadModel(np.array(KERNEL), BIAS),
                          seed=seed)
        responder.session = session
        session.run()
    expected = []
    for seed in (5, 6):
        rng = np.random.Generator(np.random.PCG64(0))
        rng.bit_generator.state = KeyedStream("policy").stream(seed).bit_generator.state
        expected += [float(rng.random()) for _ in range(5)]
    assert seen == expected


def test_stop_and_continue_reach_the_domain_at_once_and_a_domain_without_hooks_is_fine(caplog):
    session, domain, *_ = scripted()
    assert session.control.stop("tablet") and session.control.resume("monitor")
    assert session.control.stop("monitor")
    assert domain.hooks == [("stop", "tablet"), ("continue", "monitor"), ("stop", "monitor")]

    class Bare:  # a duck-typed domain that defines neither hook
        name = "bare"
        skills = domain.skills
        queries = domain.queries
        confidence_model = domain.confidence_model

    bare = Session(Bare(), Scripted(), Responder(), TaskSettings(3, 1, 0.5), UserTargets(0.4, 0.5),
                   EngagementParams(1.0, 1.0, 0.1), WorkloadModel(np.array(KERNEL)))
    with caplog.at_level(logging.DEBUG, logger="empc_core.run_control"):
        assert bare.control.stop("tablet") and bare.control.resume("tablet")
    assert not caplog.records  # no listener failed
    assert bare.domain_label == "domain 'bare'"


def test_request_g_des_refuses_what_is_outside_0_1_and_says_so():
    session, *_ = scripted()
    for bad in (-0.01, 1.01, math.nan):
        with pytest.raises(ValueError) as info:
            session.request_g_des(bad)
        assert str(info.value) == f"g_des must lie in [0, 1], got {bad}"
    session.request_g_des(1)
    assert session._g_des_request == 1.0 and isinstance(session._g_des_request, float)


# ---------------------------------------------------------------- resuming from the log


def _cut_after_the_chat_of_step_2():
    """The scripted run's events up to the answer of step 2's chat (step 1 finished)."""
    from empc_core.resume import ResumePoint

    session, *_ = scripted()
    session.run()
    events = session.observers[0].events
    cut = next(i for i, e in enumerate(events) if e["event"] == "answer" and e["t"] == 2)
    return ResumePoint.from_events(events[: cut + 1]), session.run()


def test_a_resumed_run_keeps_the_finished_steps_and_restores_engagement_workload_and_numbering():
    point, whole = _cut_after_the_chat_of_step_2()
    assert (point.next_step, point.answered, point.query_id, point.seed) == (1, ((1, "point"), (2, "chat")), 3, 5)
    session, domain, policy, _ = scripted()
    session.seed = 9  # the log's seed wins
    result = session.run(resume=point)
    assert session.seed == 5 and policy.seeds == [5]
    assert result.steps[0] == whole.steps[0]  # kept as logged, every field
    # restored: point at t = 1 and chat at t = 2 (K 0.6): g_2 = a·0.6 + (1 − a)·0.6 = 0.6 at age 0;
    # w_2 = 0.01 + (0.03 + 0.02) + (0.02·2 + 0.01) = 0.11. The chat of (2, 0) was answered before the
    # cut: it is not asked again and its decision is not made again; the motion of (2, 0) runs.
    # Step 3: g = 0.5·0.6 = 0.3; w = 0.01 + (0.02 + 0.01) = 0.04 (one chat a lag back).
    events = session.observers[0].events
    assert events[0]["resumed_at_step"] == 1 and events[0]["g_des"] == 0.4
    decisions = [e for e in events if e["event"] == "decision"]
    assert [(e["t"], e["attempt"]) for e in decisions] == [(3, 0), (3, 1)]
    assert decisions[0]["workload_before"] == pytest.approx(0.04)
    assert [e["query_id"] for e in events if e["event"] == "query"] == [4]
    assert [e["t"] for e in events if e["event"] == "answer"] == [3]
    assert [e["t"] for e in events if e["event"] == "motion"] == [2, 3, 3]
    two, three = result.steps[1], result.steps[2]
    assert (two.t, two.queries, two.attempts, two.success) == (2, ("chat",), 1, True)
    assert two.engagement == pytest.approx(0.6) and two.workload == pytest.approx(0.11)
    assert (three.t, three.g_des, three.success) == (3, 0.7, False)
    assert three.engagement == pytest.approx(0.3) and three.workload == pytest.approx(0.04)
    assert domain.answers.keys() == {(2, 0), (3, 0), (3, 1)}  # step 1 is not run again


def test_resume_refuses_another_seed_an_unknown_query_and_another_plan_and_ends_a_finished_run():
    from dataclasses import replace

    point, _ = _cut_after_the_chat_of_step_2()
    session, *_ = scripted()
    with pytest.raises(ValueError) as info:
        session.run(seed=6, resume=point)
    assert str(info.value) == "resume: the log's run has seed 5, not 6"
    session.run(seed=5, resume=point)  # the same seed given twice is fine
    done = replace(point, steps=point.steps + ({**point.steps[0], "t": 2, "skill": "b", "target": "t2"},
                                               {**point.steps[0], "t": 3, "target": "t3"}))
    finished, domain, *_ = scripted()
    result = finished.run(resume=done)  # every step finished, only the session's end was lost
    assert [s.t for s in result.steps] == [1, 2, 3] and domain.answers == {}
    assert [e["event"] for e in finished.observers[0].events] == ["session_start", "session_end"]
    with pytest.raises(ValueError) as info:
        scripted()[0].run(resume=replace(point, answered=((1, "wave"),)))
    assert str(info.value) == "resume: the log answers query 'wave', which this domain does not have"
    other = replace(point, steps=({**point.steps[0], "skill": "b"},))
    with pytest.raises(ValueError) as info:
        scripted()[0].run(resume=other)
    assert str(info.value) == ("resume: finished step 1 of the log is b 't1', the plan's step 1 is a 't1': "
                               "not the same run")


# ---------------------------------------------------------------- the smaller paths of the loop


def _one_step_session(responder, domain=None, kernel=KERNEL, bias=BIAS, observers=True):
    domain = domain or Toy()
    session = Session(domain, Scripted(), responder, TaskSettings(3, 1, 0.5), UserTargets(0.4, 0.5),
                      EngagementParams(math.log(2) / 30.0, 30.0, 0.2), WorkloadModel(np.array(kernel), bias),
                      observers=[EventRecorder()] if observers else [], seed=5)
    responder.session = session
    return session, domain


class Replies(Responder):
    """Answers every query with ``reply``; ``needs_truth`` as given."""

    def __init__(self, reply, needs_truth=False):
        super().__init__()
        self.reply = reply
        self.needs_truth = needs_truth

    def ask(self, request):
        self.requests.append(request)
        return self.reply


def test_a_no_answer_with_an_empty_reason_is_still_no_answer():
    session, domain = _one_step_session(Replies(NoAnswer("")))
    result = session.run()
    assert [s.queries for s in result.steps] == [(), (), ()]
    assert set(domain.answers.values()) == {None}
    answers = [e for e in session.observers[0].events if e["event"] == "answer"]
    assert answers and all(e["answered"] is False and "reason" not in e and "details" not in e for e in answers)


def test_the_recorded_workload_is_clipped_to_0_1():
    # every query answered: point [2, 1] at step 1 with weights 0.5 → w = 0.9 + 1.5 + 0.5 − 0.9 > 1
    session, _ = _one_step_session(Replies(POINTS), kernel=[[0.5, 0.5], [0.5, 0.5]], bias=0.9)
    assert [s.workload for s in session.run().steps] == [1.0, 1.0, 1.0]
    session, _ = _one_step_session(Replies(None), bias=-0.5)  # nothing answered: w = −0.5
    steps = session.run().steps
    assert [s.workload for s in steps] == [0.0, 0.0, 0.0]
    decision = next(e for e in session.observers[0].events if e["event"] == "decision")
    assert decision["workload_before"] == pytest.approx(-0.5)  # the policy sees it unclipped


def test_a_responder_that_needs_the_truth_gets_it_checked():
    from empc_core.errors import PluginContractError

    class NoTruth(Toy):
        def query_request(self, query, attempt):
            return QueryRequest(query, attempt.step, attempt.index, "Which?", options=["x", "y"])

    session, _ = _one_step_session(Replies(CHAT, needs_truth=True), domain=NoTruth())
    with pytest.raises(PluginContractError) as info:
        session.run()
    assert str(info.value).startswith("domain 'toy': query_request gave no truth for query 'chat';")
    session, _ = _one_step_session(Replies(CHAT), domain=NoTruth())  # a person needs none
    session.run()


def test_a_grey_image_has_its_size_logged_width_first():
    class Grey(Toy):
        def query_request(self, query, attempt):
            return QueryRequest(query, attempt.step, attempt.index, "Where?", image=np.zeros((4, 6), np.uint8),
                                truth={"points": [[1.0, 2.0]]})

    session, _ = _one_step_session(Replies(POINTS), domain=Grey())
    session.run()
    queries = [e for e in session.observers[0].events if e["event"] == "query"]
    assert queries and all(e["image_size"] == [6, 4] and "subject" not in e for e in queries)


def test_contract_errors_name_the_domain_and_the_step():
    from empc_core.errors import PluginContractError

    class Predicts(Script):
        def predict(self, step):
            return 2.0 if step.index == 2 else None

    domain = Toy()
    domain.confidence_model = Predicts()
    session, _ = _one_step_session(Replies(None), domain=domain)
    with pytest.raises(PluginContractError) as info:
        session.run()
    assert str(info.value) == ("domain 'toy': confidence_model.predict returned 2.0 for step 2; it must be None "
                               "(no prediction) or a finite number in [0, 1]")

    class Nameless(Toy):
        pass

    del Toy.name  # a domain object without a name is labelled by its type
    try:
        session, _ = _one_step_session(Replies(None), domain=Nameless(), observers=False)
    finally:
        Toy.name = "toy"
    assert session.domain_label == "domain 'Nameless'"


class Slider(Replies):
    """Answers nothing; moves the g_des slider to 0.9 while the last question of step 1 is open."""

    def ask(self, request):
        if (request.step.index, request.attempt) == (1, 1):
            self.session.request_g_des(0.9)
        return None


@pytest.mark.parametrize("overrides", [False, True])
def test_the_users_slider_and_the_schedule_by_the_rule_of_user_targets(overrides):
    session, _ = _one_step_session(Slider(None))
    session.user = UserTargets(0.4, 0.5, {}, {2: 0.3, 3: 0.1}, schedule_overrides_user=overrides)
    steps = session.run().steps
    changes = [{k: v for k, v in e.items() if k != "event"} | {"event": e["event"]}
               for e in session.observers[0].events if e["event"].startswith("g_des")]
    if overrides:  # the user's choice, then the schedule, at step 2; the schedule again at step 3
        assert changes == [{"event": "g_des_change", "t": 2, "g_des": 0.9, "source": "user"},
                           {"event": "g_des_change", "t": 2, "g_des": 0.3, "source": "schedule"},
                           {"event": "g_des_change", "t": 3, "g_des": 0.1, "source": "schedule"}]
        assert [s.g_des for s in steps] == [0.4, 0.3, 0.1]
    else:  # the user's choice wins at step 2 (asked at the same decision) and at step 3 (chosen before)
        reason = "the user's own choice wins (user.schedule_overrides_user: false)"
        assert changes == [{"event": "g_des_schedule_skipped", "t": 2, "g_des": 0.3, "kept": 0.9, "reason": reason},
                           {"event": "g_des_change", "t": 2, "g_des": 0.9, "source": "user"},
                           {"event": "g_des_schedule_skipped", "t": 3, "g_des": 0.1, "kept": 0.9, "reason": reason}]
        assert [s.g_des for s in steps] == [0.4, 0.9, 0.9]


# ---------------------------------------------------------------- an engagement estimator and a true user


class Spy:
    """An estimator that keeps what it is told and gives fixed answers (``EstimatorContext`` in)."""

    def __init__(self, ctx):
        from empc_core.models import EngagementState

        self.ctx = ctx
        self.state = EngagementState(0.25, 0)
        self.signals, self.reports, self.observed = [], [], []

    def observe_answer(self, signal):
        self.signals.append(signal)

    def observe_report(self, t, value):
        self.reports.append((t, value))

    def observe(self, t, impact):  # must not be used when observe_answer exists
        self.observed.append((t, impact))

    def planning(self):
        from empc_core.estimators.base import PlanningModel
        from empc_core.models import EngagementState

        # its K(q) of chat changes once it has heard three answers or lapses
        return PlanningModel(EngagementState(0.33, 0), 0.8, {"chat": 0.9 if len(self.signals) < 3 else 0.8})

    def estimate(self, t):
        from empc_core.estimators.base import Estimate

        return Estimate(0.1 * t, 0.01, 0.05, 0.5)

    def value(self, t):
        return 0.42

    def profile(self):
        return {"seen": len(self.signals)}


class Truth:
    def __init__(self):
        self.observed = []

    def observe(self, t, name):
        self.observed.append((t, name))

    def value(self, t):
        return 0.7 + 0.01 * t


class TrueUser(Responder):
    """The scripted answers, from a simulated person with a true engagement and a self-report at step 2."""

    def true_engagement(self, params, queries):
        self.made = (params, queries)
        self.truth = Truth()
        return self.truth

    def self_report(self, t):
        return 0.5 if t == 2 else None


def _estimated(resume=None):
    domain, policy, responder = Toy(), Scripted(), TrueUser()
    spies = []
    session = Session(domain, policy, responder, TaskSettings(3, 1, 0.5),
                      UserTargets(0.4, 0.5, {"chat": 0.6}, {3: 0.7}),
                      EngagementParams(math.log(2) / 30.0, 30.0, 0.2), WorkloadModel(np.array(KERNEL), BIAS),
                      observers=[EventRecorder()], seed=5,
                      estimator=lambda ctx: spies.append(Spy(ctx)) or spies[-1], estimator_state={"old": 1})
    responder.session = session
    result = session.run(resume=resume)
    return session, result, spies[0], responder, policy


def test_the_estimator_is_told_every_answer_and_report_and_plans_and_records_what_it_says():
    from empc_core.estimators.base import AnswerSignal, Estimate

    session, result, spy, responder, policy = _estimated()
    ctx = spy.ctx
    assert ctx.params is session.engagement_params and ctx.queries is session.queries
    assert ctx.truth is responder.truth and ctx.profile == {"old": 1} and ctx.seed == 5
    assert responder.made == (session.engagement_params, session.queries)
    q = session.queries
    assert spy.signals == [
        AnswerSignal(1, q.get("point"), True, 2.0, True, None, False),
        AnswerSignal(1, q.get("chat"), False, None, None, 2, False),  # forced: it could not lapse
        AnswerSignal(2, q.get("chat"), True, 1.0, True, 2, True),
        AnswerSignal(3, q.get("point"), False, None, None, None, False),
    ]
    assert spy.observed == []  # the estimator's own update only
    assert responder.truth.observed == [(1, "point"), (2, "chat")]  # the answered ones
    assert spy.reports == [(2, 0.5)]
    events = session.observers[0].events
    report = events.index({"event": "self_report", "t": 2, "value": 0.5})
    assert events[report + 1]["event"] == "step_end" and events[report + 1]["t"] == 2
    assert [s.engagement for s in result.steps] == [0.7 + 0.01 * t for t in (1, 2, 3)]  # the true g_t
    ends = [e for e in events if e["event"] == "step_end"]
    for t, e in enumerate(ends, start=1):
        assert (e["estimate"], e["estimate_sd"], e["estimate_lo"], e["estimate_hi"]) == (0.1 * t, 0.01, 0.05, 0.5)
    assert result.estimates == [Estimate(0.1 * t, 0.01, 0.05, 0.5) for t in (1, 2, 3)]
    assert result.profile == {"seen": 4}
    for i, s in enumerate(policy.states):  # E-MPC plans with the estimator's model, its K(q) included
        assert (s.engagement.g_tk, s.engagement.t_k, s.step_decay) == (0.33, 0, 0.8)
        assert s.queries.get("chat").impact == (0.9 if i < 3 else 0.8) and s.queries.get("point").impact == 1.0
        assert s.queries is policy.states[0 if i < 3 else 3].queries  # built once per set of impacts
    assert session.queries.get("chat").impact == 0.6  # the session's own set is untouched


def test_a_resumed_run_tells_the_estimator_and_the_true_user_the_logged_answers():
    from empc_core.estimators.base import AnswerSignal

    point, _ = _cut_after_the_chat_of_step_2()
    session, result, spy, responder, _ = _estimated(resume=point)
    q = session.queries
    assert spy.signals[:2] == [AnswerSignal(1, q.get("point"), True), AnswerSignal(2, q.get("chat"), True)]
    assert responder.truth.observed[:2] == [(1, "point"), (2, "chat")]
    assert spy.observed == []


def test_the_world_stream_reaches_the_confidence_model_and_execute():
    class Drawing(Script):
        def confidence(self, attempt, rng):
            self.drawn = float(rng.random())
            return super().confidence(attempt, rng)

    session, domain, *_ = scripted(observe=False)
    domain.confidence_model = Drawing()
    session.run()
    world = KeyedStream("world")
    for key in CONFIDENCE:  # prepare_attempt draws first, the confidence second, execute third
        draws = world.stream(5, *key).random(3)
        assert domain.world[key] == draws[0] and domain.executed[key] == draws[2]
    assert domain.confidence_model.drawn == float(world.stream(5, 3, 1).random(2)[1])


def _pressed(press, timeout=10.0):
    """The scripted run with ``press`` {(t, attempt): [(kind, source)]} made during execute, in a
    thread; its events (wall-clock stamps set aside), or None when it was still held at ``timeout``."""
    from empc_core.testing import SessionThread

    session, domain, *_ = scripted()
    domain.control, domain.press = session.control, press
    run = SessionThread(session).start()
    if not run.join(timeout):
        run.end(timeout)  # let it end (RunStopped in the thread)
        return None
    if run.error is not None:
        raise run.error
    return [{k: v for k, v in e.items() if k not in ("at", "held_s")} for e in session.observers[0].events
            if e["event"] in ("stop", "continue")]


def test_a_press_during_a_motion_is_logged_at_the_next_decision_and_the_last_at_the_end():
    presses = _pressed({(1, 0): [("stop", "tablet"), ("resume", "monitor")], (3, 1): [("stop", "operator")]})
    assert presses == [
        {"event": "stop", "source": "tablet", "t": 1, "attempt": 1, "before": "decision"},
        {"event": "continue", "source": "monitor", "t": 1, "attempt": 1, "before": "decision"},
        {"event": "stop", "source": "tablet", "t": 2, "attempt": 0, "before": "motion"},  # the script's own
        {"event": "continue", "source": "monitor", "t": 2, "attempt": 0, "before": "motion"},
        # a Stop during the last motion is logged before session_end, at step T, and does not hold the end
        {"event": "stop", "source": "operator", "t": 3, "attempt": 0, "before": "end"},
    ]


def test_a_stop_holds_the_next_decision_until_continue():
    import threading
    import time

    session, domain, *_ = scripted()
    domain.control, domain.press = session.control, {(1, 0): [("stop", "tablet")]}
    thread = threading.Thread(target=session.run, daemon=True)
    thread.start()
    events = session.observers[0].events
    deadline = time.monotonic() + 30.0
    while not any(e["event"] == "stop" for e in events):  # logged at the checkpoint, then it holds
        assert time.monotonic() < deadline and thread.is_alive()
        time.sleep(0.01)
    assert thread.is_alive()
    assert [(e["t"], e["attempt"]) for e in events if e["event"] == "decision"] == [(1, 0)]  # none while held
    assert session.control.resume("tablet")
    thread.join(30.0)
    assert not thread.is_alive()
    kinds = [e["event"] for e in events]
    assert kinds[kinds.index("stop") + 1: kinds.index("stop") + 3] == ["continue", "decision"]


def test_a_domain_without_a_robot_a_responder_without_reset_or_needs_truth():
    class NoTruth(Toy):
        def query_request(self, query, attempt):
            return QueryRequest(query, attempt.step, attempt.index, "Which?", options=["x", "y"])

    class Plain:  # answers nothing; has no reset, no needs_truth
        def ask(self, request):
            return None

    saved = Toy.robot, Toy.robot_home
    del Toy.robot, Toy.robot_home
    try:
        session, _ = _one_step_session(Plain(), domain=NoTruth())
        session.run()  # no truth needed, nothing to reset
        start = session.observers[0].events[0]
        assert "robot" not in start and "robot_home" not in start
        Toy.robot, Toy.robot_home = "", (0.0, 1.5)  # no robot: its home is not logged either
        session, _ = _one_step_session(Plain())
        session.run()
        start = session.observers[0].events[0]
        assert "robot" not in start and "robot_home" not in start
    finally:
        Toy.robot, Toy.robot_home = saved


def test_each_contract_error_names_the_domain():
    from empc_core.errors import PluginContractError

    class Broken(Toy):
        def __init__(self, method):
            super().__init__()
            self.method = method

        def task_plan(self, rng):
            return [] if self.method == "task_plan" else super().task_plan(rng)

        def prepare_attempt(self, step, index, rng):
            return None if self.method == "prepare_attempt" else super().prepare_attempt(step, index, rng)

        def query_request(self, query, attempt):
            return None if self.method == "query_request" else super().query_request(query, attempt)

        def execute(self, attempt, answer, rng):
            return None if self.method == "execute" else super().execute(attempt, answer, rng)

    class Nan(Script):
        def confidence(self, attempt, rng):
            return math.nan

    for method in ("task_plan", "prepare_attempt", "query_request", "execute", "confidence"):
        domain = Broken(method)
        if method == "confidence":
            domain.confidence_model = Nan()
        session, _ = _one_step_session(Replies(POINTS), domain=domain)
        with pytest.raises(PluginContractError) as info:
            session.run()
        assert str(info.value).startswith(f"domain 'toy': {'confidence_model.' if method == 'confidence' else ''}"
                                          f"{method} returned "), str(info.value)


def test_a_session_is_seeded_0_unless_told_and_g_des_0_may_be_requested():
    session = Session(Toy(), Scripted(), Replies(None), TaskSettings(3, 1, 0.5), UserTargets(0.4, 0.5),
                      EngagementParams(1.0, 1.0, 0.1), WorkloadModel(np.array(KERNEL)))
    assert session.seed == 0
    session.request_g_des(0.0)
    assert [s.g_des for s in session.run().steps] == [0.0, 0.0, 0.0]


# ---------------------------------------------------------------- resuming at an attempt; retry counts


def test_a_question_answered_before_the_cut_is_replayed_into_its_attempt_not_asked_again():
    from empc_core.resume import ResumePoint

    session, *_ = scripted()
    session.run()
    events = session.observers[0].events
    cut = next(i for i, e in enumerate(events) if e["event"] == "answer" and e["t"] == 1)  # (1, 0)'s point
    point = ResumePoint.from_events(events[: cut + 1])
    resumed, domain, policy, responder = scripted()
    resumed.run(resume=point)
    # the logged answer reaches execute as the answer of (1, 0), with the logged fields
    replayed = domain.answers[(1, 0)]
    assert (replayed.query, replayed.value, replayed.source, replayed.response_time_s, replayed.correct) == \
        ("point", {"points": [[1.0, 2.0]]}, "sim", 2.0, True)
    again = resumed.observers[0].events
    assert [(e["t"], e["attempt"]) for e in again if e["event"] == "decision"] == [(1, 1), (2, 0), (3, 0), (3, 1)]
    assert [e["query_id"] for e in again if e["event"] == "query"] == [2, 3, 4]  # numbering goes on
    assert [(e["t"], e["attempt"], e["assisted"]) for e in again if e["event"] == "motion"][0] == (1, 0, True)
    assert (1, 0) not in [(s.t, s.attempt) for s in policy.states]
    assert [(r.step.index, r.attempt) for r in responder.requests] == [(1, 1), (2, 0), (3, 1)]
    assert resumed.run(resume=point).steps[0].queries == ("point",)


def test_the_retry_counts_each_decision_is_shown():
    # per skill: (steps, forced steps that asked, steps whose first attempt had C <= tau_c, both);
    # step 1 (a): (1, 0) 0.9, (1, 1) 0.3 forced and asked; step 2 (b): (2, 0) 0.5 low, not forced;
    # step 3 (a): (3, 0) 0.2 low, (3, 1) 0.5 forced and asked
    class Counting(Scripted):
        def decide(self, state):
            self.counts = getattr(self, "counts", []) + [dict(state.retry_counts)]
            return super().decide(state)

    domain, policy, responder = Toy(), Counting(), Responder()
    session = Session(domain, policy, responder, TaskSettings(3, 1, 0.5), UserTargets(0.4, 0.5, {"chat": 0.6}),
                      EngagementParams(math.log(2) / 30.0, 30.0, 0.2), WorkloadModel(np.array(KERNEL), BIAS), seed=5)
    responder.session = session
    session.run()
    after_1 = {"a": (1, 1, 0, 0)}
    after_2 = {"a": (1, 1, 0, 0), "b": (1, 0, 1, 0)}
    assert policy.counts == [{}, {}, after_1, after_2, after_2]
    assert dict(policy.states[-1].retry_counts) == {"a": (2, 2, 1, 1), "b": (1, 0, 1, 0)}


def test_a_step_cut_after_its_successful_attempt_is_not_run_again():
    from empc_core.resume import ResumePoint

    session, *_ = scripted()
    session.run()
    events = session.observers[0].events
    cut = next(i for i, e in enumerate(events) if e["event"] == "attempt" and e["t"] == 2)  # (2, 0) succeeded
    point = ResumePoint.from_events(events[: cut + 1])
    resumed, domain, *_ = scripted()
    steps = resumed.run(resume=point).steps
    assert (1, 0) not in domain.answers and (2, 0) not in domain.answers  # neither step runs again
    two = steps[1]
    assert (two.t, two.attempts, two.success, two.queries) == (2, 1, True, ("chat",))
    assert [(e["t"], e["attempt"]) for e in resumed.observers[0].events if e["event"] == "attempt"] == [(3, 0), (3, 1)]
    # cut after the chat of (2, 0) was answered: its motion runs with no assistance (chat only engages)
    point, _ = _cut_after_the_chat_of_step_2()
    resumed, domain, *_ = scripted()
    resumed.run(resume=point)
    assert domain.answers[(2, 0)] is None
