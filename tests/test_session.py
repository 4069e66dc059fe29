"""A full session with the feeding domain (paper-notes §5): the loop and what it records."""

import math
import signal

import numpy as np
import pytest

from empc_core.config import parse_run_config
from empc_core.defaults import deep_merge
from empc_core.runner import build_session
from empc_core.operator_signals import OperatorSignal
from empc_core.session import Session

K = {"shape_mcq": 0.5, "draw_points": 1.0}  # the feeding defaults
LOAD = {"shape_mcq": 1.0 + 1.0, "draw_points": 2.0 + 2.0}  # q_d + q_rd


class Recorder:
    def __init__(self):
        self.events = []
        self.closed = False

    def on_event(self, event):
        self.events.append(event)

    def close(self):
        self.closed = True


class SpyPolicy:
    """Delegates to a policy and keeps every decision state it was shown."""

    def __init__(self, inner):
        self.inner = inner
        self.name = inner.name
        self.states = []

    def reset(self, seed=None):
        self.inner.reset(seed)

    def decide(self, state):
        self.states.append(state)
        return self.inner.decide(state)


def config(policy: str = "empc", seed: int = 0, **sections) -> dict:
    base = {"domain": {"name": "feeding"}, "policy": {"name": policy}, "seed": seed}
    return deep_merge(base, sections)


def session(policy: str = "empc", seed: int = 0, observers=(), **sections) -> Session:
    return build_session(parse_run_config(config(policy, seed, **sections)), extra_observers=list(observers))


def replay_engagement(steps, g0=0.1, a=math.exp(-0.5)):
    """eq. 1 replayed from the recorded queries."""
    g_tk, t_k, out = g0, 0, []
    for rec in steps:
        for q in rec.queries:
            d = a ** (rec.t - t_k)
            g_tk, t_k = d * g_tk + (1 - d) * K[q], rec.t
        out.append(g_tk * a ** (rec.t - t_k))
    return out


def replay_workload(steps, h=10, w=0.025):
    """eq. 3 replayed from the recorded queries, clipped to [0, 1]."""
    per_step = [sum(LOAD[q] for q in rec.queries) for rec in steps]
    return [min(1.0, max(0.0, w * sum(per_step[max(0, i - h + 1) : i + 1]))) for i in range(len(steps))]


CASES = [
    ("empc", {}),
    ("no_workload_cst", {"user": {"g_des": 0.8}}),
    ("no_fake_queries", {"user": {"g_des": 0.2}}),
    ("always_query", {"task": {"steps": 15}}),
    ("random", {"user": {"g_des": 0.8, "tau_w": 0.25}}),
    ("periodic", {"task": {"max_retries": 0}}),
    ("task_confidence_aware", {"task": {"max_retries": 1}, "domain": {"options": {"p_success": 0.6}}}),
]


@pytest.mark.parametrize("policy, sections", CASES)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_step_record_invariants(policy, sections, seed):
    cfg = parse_run_config(config(policy, seed, **sections))
    result = build_session(cfg).run()
    steps = result.steps
    T, tau_r = cfg.task.steps, cfg.task.max_retries
    assert [s.t for s in steps] == list(range(1, T + 1))
    for s in steps:
        assert 1 <= s.attempts <= 1 + tau_r
        assert s.success or s.attempts == 1 + tau_r  # a failed step used up its retries
        assert 0.0 <= s.engagement <= 1.0
        assert 0.0 <= s.workload <= 1.0
        assert s.g_des == cfg.user.g_des and s.tau_w == cfg.user.tau_w
        assert len(s.queries) <= s.attempts
        assert set(s.queries) <= set(K)
        assert s.skill in ("skewer", "scoop", "twirl")
    np.testing.assert_allclose([s.engagement for s in steps], replay_engagement(steps), rtol=0, atol=1e-12)
    np.testing.assert_allclose([s.workload for s in steps], replay_workload(steps), rtol=0, atol=1e-12)
    arrays = result.arrays()
    assert all(v.shape == (T,) for v in arrays.values())
    assert result.metrics.skill_success == pytest.approx(np.mean(arrays["success"]))


def test_calibrated_impacts_drive_the_engagement():
    # the hard query asked at every step with K = 0.8: g_t − 0.8 = a^t (0.1 − 0.8)
    result = session("always_query", user={"impacts": {"draw_points": 0.8}}).run()
    a = math.exp(-0.5)
    for s in result.steps:
        assert s.queries[0] == "draw_points"
        assert s.engagement == pytest.approx(0.8 + a**s.t * (0.1 - 0.8), abs=1e-12)


def test_forced_decisions_are_assisted_and_succeed():
    # p_assisted = 1: a forced (task-assistive) query always makes the attempt succeed
    n_forced = 0
    for seed in range(5):
        rec = Recorder()
        session("empc", seed, observers=[rec], domain={"options": {"p_success": 0.6}}).run()
        forced = [e for e in rec.events if e["event"] == "decision" and e["forced"]]
        for d in forced:
            assert d["query"] == "draw_points"
            outcome = next(e for e in rec.events if e["event"] == "attempt" and (e["t"], e["attempt"]) == (d["t"], d["attempt"]))
            assert outcome["success"] and outcome["assisted"]
        n_forced += len(forced)
    assert n_forced > 0


def test_same_seed_same_run():
    a = session("random", seed=7).run()
    b = session("random", seed=7).run()
    assert a.steps == b.steps
    assert a.metrics == b.metrics
    s = session("empc", seed=3)
    assert s.run().steps == s.run().steps
    assert s.run(seed=4).steps == session("empc", seed=4).run().steps


def test_same_seed_same_run_when_answers_matter():
    # make the multiple-choice question task-assistive and let the simulated user err half the
    # time: a wrong answer leaves the attempt unassisted, so the user's draws decide outcomes
    s = session(
        "always_query",
        domain={"options": {"p_success": 0.3, "queries": {"shape_mcq": {"assists": ["skewer", "scoop", "twirl"]}}}},
        responder={"options": {"choice_error": 0.5}},
    )
    runs = [tuple(r.success for r in s.run(seed=0).steps) for _ in range(4)]
    assert len(set(runs)) == 1


def test_different_seeds_differ():
    runs = {tuple((s.skill, s.attempts, s.queries) for s in session("random", seed=k).run().steps) for k in range(5)}
    assert len(runs) > 1


def test_g_des_schedule_takes_effect_at_the_given_step():
    rec = Recorder()
    s = session("empc", observers=[rec], user={"g_des": 0.5, "g_des_schedule": [{"step": 4, "g_des": 0.2}, {"step": 8, "g_des": 0.9}]})
    spy = SpyPolicy(s.policy)
    s.policy = spy
    steps = s.run().steps
    assert [r.g_des for r in steps] == [0.5] * 3 + [0.2] * 4 + [0.9] * 3
    for st in spy.states:
        assert st.g_des == (0.5 if st.t < 4 else 0.2 if st.t < 8 else 0.9)
    changes = [e for e in rec.events if e["event"] == "g_des_change"]
    assert [(e["t"], e["g_des"], e["source"]) for e in changes] == [(4, 0.2, "schedule"), (8, 0.9, "schedule")]


def test_observers_receive_events_in_order():
    rec = Recorder()
    result = session("empc", observers=[rec], task={"steps": 6}).run()
    kinds = [e["event"] for e in rec.events]
    assert kinds[0] == "session_start"
    assert kinds[-1] == "session_end"
    assert kinds.count("session_start") == kinds.count("session_end") == 1
    assert rec.events[0]["T"] == 6 and len(rec.events[0]["skills"]) == 6
    ends = [e for e in rec.events if e["event"] == "step_end"]
    assert [e["t"] for e in ends] == list(range(1, 7))
    assert kinds.count("decision") == kinds.count("attempt") == sum(s.attempts for s in result.steps)
    assert kinds.count("query") == kinds.count("answer")
    # within a step: decision before its attempt; the step's events before its step_end
    t_seen = 0
    last = None
    for e in rec.events[1:-1]:
        if e["event"] == "step_end":
            assert e["t"] == t_seen + 1
            t_seen = e["t"]
        elif "t" in e:
            assert e["t"] == t_seen + 1
        if e["event"] == "attempt":
            assert last["event"] == "motion" and last["attempt"] == e["attempt"]
        last = e
    assert rec.events[-1]["metrics"] == result.metrics.as_dict()
    for e, s in zip(ends, result.steps):
        assert e["engagement"] == s.engagement and e["workload"] == s.workload
        assert e["queries"] == list(s.queries)


def test_never_query_with_certain_success():
    result = session("never_query", domain={"options": {"p_success": 1.0}}).run()
    a = math.exp(-0.5)
    for s in result.steps:
        assert s.success and s.attempts == 1 and s.queries == ()
        assert s.engagement == pytest.approx(0.1 * a**s.t)  # pure decay from g_0 = 0.1
        assert s.workload == 0.0
    assert result.metrics.skill_success == 1.0
    assert result.metrics.workload_compliance == 1.0


def test_request_g_des_applies_at_the_next_decision():
    s = session("empc")
    spy = SpyPolicy(s.policy)
    s.policy = spy

    class Slider:
        def on_event(self, event):
            if event["event"] == "step_end" and event["t"] == 3:
                s.request_g_des(0.9)

        def close(self):
            pass

    s.observers.append(Slider())
    steps = s.run().steps
    assert [r.g_des for r in steps] == [0.5] * 3 + [0.9] * 7
    assert all(st.g_des == (0.5 if st.t <= 3 else 0.9) for st in spy.states)


def test_request_g_des_mid_step_applies_to_the_next_attempt():
    # p_success = 0 and never asking: every step takes 1 + τ_r attempts
    s = session("never_query", domain={"options": {"p_success": 0.0}})
    spy = SpyPolicy(s.policy)
    s.policy = spy

    class Slider:
        def on_event(self, event):
            if event["event"] == "decision" and (event["t"], event["attempt"]) == (2, 0):
                s.request_g_des(0.3)

        def close(self):
            pass

    s.observers.append(Slider())
    s.run()
    seen = [(st.t, st.attempt, st.g_des) for st in spy.states[:6]]
    assert seen == [(1, 0, 0.5), (1, 1, 0.5), (1, 2, 0.5), (2, 0, 0.5), (2, 1, 0.3), (2, 2, 0.3)]


@pytest.mark.parametrize("bad", [-0.1, 1.5])
def test_request_g_des_rejects_values_outside_0_1(bad):
    with pytest.raises(ValueError, match="g_des must lie in \\[0, 1\\]"):
        session("empc").request_g_des(bad)


def test_decision_states_match_what_was_recorded():
    s = session("empc", seed=5, user={"g_des": 0.8})
    spy = SpyPolicy(s.policy)
    s.policy = spy
    steps = s.run().steps
    by_step = {r.t: r for r in steps}
    for st in spy.states:
        assert st.T == 10 and st.tau_r == 2 and st.tau_c == 0.5
        assert st.skill == by_step[st.t].skill
        assert st.attempt < by_step[st.t].attempts
        if st.attempt == 0:  # nothing asked yet in this step
            assert not st.history[0].any()


def test_a_missed_answer_is_logged_with_its_reason_and_the_attempt_runs_unassisted():
    from empc_core.domain import NoAnswer
    from empc_core.testing import EventRecorder

    class Lapsing:
        def ask(self, request):
            return NoAnswer("timeout: no answer within 30 s")

    recorder = EventRecorder()
    events = recorder.events
    cfg = parse_run_config({"domain": {"name": "feeding"}, "policy": {"name": "always_query"}, "task": {"steps": 3}})
    session = build_session(cfg, extra_observers=[recorder])
    session.responder = Lapsing()
    result = session.run(0)
    answers = [e for e in events if e["event"] == "answer"]
    assert answers and all(a["answered"] is False and a["reason"] == "timeout: no answer within 30 s" for a in answers)
    assert all(not e["assisted"] for e in events if e["event"] == "attempt")
    assert all(s.queries == () and s.workload == 0.0 for s in result.steps)  # nothing counts as asked


@pytest.mark.parametrize("interruption, words", [
    (KeyboardInterrupt(), "Ctrl-C in the terminal"),
    (OperatorSignal(signal.SIGTERM), "SIGTERM: the system asked the run to end"),
    (ValueError("bad plate"), "an error: ValueError: bad plate")], ids=["Ctrl-C", "SIGTERM", "error"])
def test_the_driver_hears_why_a_run_ended_early_before_its_end(interruption, words):
    # a driver that moves at a run's end (the ros2 driver's return_home) reads it and leaves the
    # arm where it is (tests/test_kortex_rehearsal.py); first the session stops the run itself,
    # so the driver's on_stop stops a motion in progress and the stop is logged with why; the
    # next run of the session starts anew, unheld
    from empc_core.testing import EventRecorder

    recorder = EventRecorder()
    s = session(task={"steps": 4}, observers=[recorder])
    heard, during = [], []
    real_end, real_stop = s.driver.end_run, s.driver.on_stop
    s.driver.end_run = lambda: (heard.append(s.driver.ended_by), real_end())
    s.driver.on_stop = lambda source: (heard.append(f"on_stop {source}"), real_stop(source))
    s.domain.end_run = lambda: heard.append("the domain's end_run")  # (after the driver's, however the run ended)
    real = s.domain.execute

    def execute(attempt, answer, world):
        if attempt.step.index == 2:
            raise interruption
        return real(attempt, answer, world)

    def prepare(step, r, world):  # the driver's word while the run is in progress
        during.append(s.driver.ended_by)
        return real_prepare(step, r, world)

    real_prepare = s.domain.prepare_attempt
    s.domain.execute, s.domain.prepare_attempt = execute, prepare
    with pytest.raises(type(interruption)):
        s.run()
    source = "error" if words.startswith("an error") else "operator"
    stops = [e for e in recorder.events if e["event"] == "stop"]
    assert [(e["source"], e["reason"], e["before"], e["t"]) for e in stops] == [(source, words, "end", 2)]
    assert recorder.kinds()[-1] == "stop"  # logged last: the run ended there
    assert s.control.stopped_by == source  # held until the next run: the views keep saying so
    assert not s.control.resume("tablet") and s.control.refused.startswith("the run has ended")
    s.domain.execute = real
    result = s.run()
    assert heard == [f"on_stop {source}", words, "the domain's end_run", "", "the domain's end_run"]
    assert set(during) == {"the run did not reach its end"}
    assert len(result.steps) == 4 and not s.control.stopped
    assert [e["event"] for e in recorder.events].count("stop") == 1  # nothing of the first run in the second


def test_a_second_ctrl_c_among_the_early_ends_listeners_still_logs_the_stop_and_tells_the_rest():
    from empc_core.testing import EventRecorder

    recorder = EventRecorder()
    s = session(task={"steps": 4}, observers=[recorder])
    heard = []

    def arm(kind, source):  # Ctrl-C again while the arm's listener stops the motion
        heard.append(("arm", kind, source))
        if source == "operator":
            raise KeyboardInterrupt

    s.control.add_listener(arm)
    s.control.add_listener(lambda kind, source: heard.append(("tablet", kind, source)))
    real = s.domain.execute

    def execute(attempt, answer, world):
        if attempt.step.index == 2:
            raise KeyboardInterrupt
        return real(attempt, answer, world)

    s.domain.execute = execute
    with pytest.raises(KeyboardInterrupt):
        s.run()
    assert heard == [("arm", "stop", "operator"), ("tablet", "stop", "operator")]
    stops = [e for e in recorder.events if e["event"] == "stop"]
    assert [(e["source"], e["reason"], e["t"]) for e in stops] == [("operator", "Ctrl-C in the terminal", 2)]
    assert s.driver.ended_by == "Ctrl-C in the terminal" and s.control.final


def test_a_domains_end_run_error_is_the_runs_after_a_good_run_and_only_logged_after_an_early_end(caplog):
    s = session(task={"steps": 2})

    def broken():
        raise RuntimeError("the camera would not let go")

    s.domain.end_run = broken
    with pytest.raises(RuntimeError, match="the camera would not let go"):
        s.run()  # a run that went to its end: the plugin's error is the run's
    real = s.domain.execute
    s.domain.execute = lambda attempt, answer, world: (_ for _ in ()).throw(KeyboardInterrupt())
    with pytest.raises(KeyboardInterrupt):
        s.run()  # ended early by Ctrl-C: that is what is raised (its exit status), the plugin's error logged
    assert "end_run failed after the run ended early" in caplog.text and "would not let go" in caplog.text
    s.domain.execute = real
