"""Stop cancels the motion (issue 18, item 3): the simulated arm stops within a tick of the tap,
the stopped attempt is logged as stopped, is neither a success nor a failure, and is done again
after Continue from the domain's safe state; a log cut while it was held resumes there."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from empc_core import contract
from empc_core.config import parse_run_config
from empc_core.domain import (Attempt, AttemptResult, ConfidenceModel, Domain, DomainContext, InteractionType,
                              Motion, MotionOutcome, QueryRequest, QuerySet, Skill, SkillLibrary, TaskPlan,
                              TaskStep, content)
from empc_core.drivers import Driver, DriverRun, SimulatedDriver, SimulatedDriverOptions
from empc_core.errors import PluginContractError
from empc_core.models import EngagementParams, WorkloadModel
from empc_core.resume import ResumePoint
from empc_core.robots import JointTrajectory
from empc_core.run_control import RunControl
from empc_core.runner import build_session
from empc_core.session import Session, TaskSettings, UserTargets
from empc_core.testing import EventRecorder, StopDuringMotion
from empc_core.control.baselines import NeverQuery
from empc_core.responders import SimulatedUser, SimulatedUserOptions

FEEDING = {"domain": {"name": "feeding", "options": {"model": "embodied", "plate": "thanksgiving"}},
           "user": {"g_des": 0.5, "tau_w": 0.5, "impacts": {"draw_points": 1.0, "shape_mcq": 0.5}}, "seed": 1}


class Recording(SimulatedDriver):
    """The simulated driver, keeping every motion it was given and how it ended."""

    def __init__(self, **options):
        super().__init__(SimulatedDriverOptions(**options))
        self.moves: list[tuple[Motion, MotionOutcome]] = []

    def execute(self, motion):
        outcome = super().execute(motion)
        self.moves.append((motion, outcome))
        return outcome


def feeding(steps=2, arm=None, **sections):
    cfg = parse_run_config({**FEEDING, "task": {"steps": steps}, **sections})
    session = build_session(cfg, "<test>", extra_observers=[EventRecorder()])
    if arm is not None:
        session.driver = arm
    return session


def events(session):
    return next(o for o in session.observers if isinstance(o, EventRecorder)).events


# ---------------------------------------------------------------- the simulated driver


def line(duration=1.0, n=2):
    times = np.linspace(0.0, duration, 51)
    positions = np.outer(times / duration, np.arange(1, n + 1) * 0.1)
    return JointTrajectory(times, positions, np.gradient(positions, times, axis=0))


def test_the_simulated_driver_is_instant_unless_the_run_is_live():
    motion = Motion("poke", ("a", "b"), (("act", line(2.0)),))
    driver = SimulatedDriver()
    driver.begin_run(DriverRun(RunControl(), live=False))
    start = time.monotonic()
    outcome = driver.run(motion)
    assert time.monotonic() - start < 0.5 and outcome.done and not driver.interruptible
    assert outcome.played_s == 2.0 and np.allclose(outcome.positions, [0.1, 0.2]) and outcome.phase == "act"
    driver.begin_run(DriverRun(RunControl(), live=True))
    assert driver.interruptible and driver.real_time


def test_stop_from_another_thread_ends_a_real_time_motion_where_the_arm_is():
    control = RunControl()
    driver = SimulatedDriver(SimulatedDriverOptions(timing="real_time"))
    driver.begin_run(DriverRun(control))
    control.add_listener(lambda kind, source: driver.on_stop(source) if kind == "stop" else None)
    seen = []
    driver.add_state_listener(lambda names, q: seen.append((tuple(names), q.copy())))
    threading.Timer(0.3, control.stop, args=("tablet",)).start()
    outcome = driver.run(Motion("poke", ("a", "b"), (("act", line(5.0)),)))
    assert outcome.stopped and outcome.reason == "stopped by the tablet" and driver.stops == 1
    assert 0.1 < outcome.played_s < 1.0  # stopped ~0.3 s into a 5 s motion, not at its end
    # the arm is where the trajectory was when it stopped: q = (0.1, 0.2) · t / 5
    assert np.allclose(outcome.positions, np.array([0.1, 0.2]) * outcome.played_s / 5.0, atol=1e-9)
    assert seen and all(names == ("a", "b") for names, _ in seen)
    assert len(seen) >= 5  # the joint states of its ticks (10 ms)
    # while the run is stopped, a motion does not start
    again = driver.run(Motion("poke", ("a", "b"), (("act", line(5.0)),)))
    assert again.stopped and again.played_s == 0.0 and driver.stops == 2


# ---------------------------------------------------------------- a feeding run stopped mid-motion


@pytest.mark.realtime
def test_stop_during_a_feeding_motion_stops_it_at_once_and_the_attempt_is_done_again_from_home():
    driver = Recording(timing="real_time", speed=10.0)
    session = feeding(arm=driver)
    stopper = StopDuringMotion(session, after_s=0.3)
    session.observers.append(stopper)
    result = session.run()
    log = events(session)
    kinds = [e["event"] for e in log]
    i = kinds.index("motion_stopped")
    stop, stopped = log[i - 1], log[i]
    assert (stop["event"], stop["source"], stop["before"]) == ("stop", "tablet", "motion")
    assert kinds[i + 1:i + 5] == ["continue", "safe_motion", "motion", "attempt"]
    assert log[i + 3].get("again") is True
    assert (stopped["t"], stopped["attempt"], stopped["source"]) == (1, 0, "tablet")
    # from the log: the motion stopped within 100 ms of the tap
    assert stop["at"] <= stopped["at"] <= stop["at"] + 0.1
    assert abs(stopped["at"] - stopper.pressed_at[0]) <= 0.1
    done = log[i + 4]
    assert 0.0 < stopped["played_s"] < done["info"]["trajectory_s"]
    # one attempt event per attempt: the stopped one is none
    assert [(e["t"], e["attempt"]) for e in log if e["event"] == "attempt"] == [(s.t, r) for s in result.steps
                                                                                for r in range(s.attempts)]
    # the safe motion starts where the arm stopped and ends at home
    motions = [m for m, _ in driver.moves]
    k = next(j for j, (_, out) in enumerate(driver.moves) if out.stopped)
    safe = motions[k + 1]
    assert safe.skill == "safe" and driver.moves[k + 1][1].done
    assert np.allclose(safe.start(), driver.moves[k][1].positions, atol=1e-9)
    assert np.allclose(safe.at(safe.duration)[1], session.domain.robot_home, atol=1e-9)
    # the attempt done again is the same motion as the one stopped
    assert np.array_equal(motions[k + 2].segments[0][1].positions, motions[k].segments[0][1].positions)

    plain = feeding(arm=SimulatedDriver(SimulatedDriverOptions(timing="instant")))
    unstopped = plain.run()
    assert result.steps == unstopped.steps  # neither a success nor a failure: the same steps ...
    assert result.metrics == unstopped.metrics  # ... and the same metrics as a run nobody stopped
    same = [e for e in log if e["event"] not in ("stop", "continue", "motion_stopped", "safe_motion")
            and not e.get("again")]
    assert same == events(plain)


@pytest.mark.realtime
def test_a_run_stopped_twice_in_the_same_attempt_holds_each_time_and_ends_the_same():
    session = feeding(steps=1, arm=SimulatedDriver(SimulatedDriverOptions(timing="real_time", speed=10.0)))
    stopper = StopDuringMotion(session, after_s=0.15, presses=3)
    session.observers.append(stopper)
    result = session.run()
    log = events(session)
    assert len(stopper.stopped) == 3 and [e["t"] for e in stopper.stopped] == [1, 1, 1]
    assert sum(e["event"] == "continue" for e in log) == 3
    assert result.steps == feeding(steps=1).run().steps


# ---------------------------------------------------------------- the session's rules


class Poke(Domain):
    """One skill whose motion is a 1 s line of two joints; ``honest`` domains return a stopped
    result when the motion was stopped, the others ignore it."""

    name = "poke"

    def __init__(self, honest=True, steps=2):
        self.honest, self.steps = honest, steps
        self.skills = SkillLibrary([Skill("poke")])
        self.queries = QuerySet([InteractionType("where", 1, 1, 1.0, frozenset({"poke"}), "points")], self.skills)
        self.confidence_model = _Sure()
        self.executed = 0

    def task_plan(self, rng):
        return TaskPlan([TaskStep(t, "poke", f"item_{t}") for t in range(1, self.steps + 1)], self.skills)

    def prepare_attempt(self, step, index, rng):
        return Attempt(step, index)

    @content("where")
    def _where(self, query, attempt):
        return QueryRequest(query, attempt.step, attempt.index, "where?", truth={"points": [[1.0, 1.0]]})

    def execute(self, attempt, answer, rng):
        self.executed += 1
        outcome = self.move(Motion("poke", ("a", "b"), (("act", line(1.0)),)))
        if outcome.stopped and self.honest:
            return AttemptResult.stopped_motion(outcome)
        return AttemptResult(True, info={"draw": float(rng.random())})


class _Sure(ConfidenceModel):
    def confidence(self, attempt, rng):
        return 1.0


def poke_session(domain, driver):
    return Session(domain, NeverQuery(), SimulatedUser(SimulatedUserOptions()), TaskSettings(len(domain.task_plan(None)), 2, 0.5),
                   UserTargets(0.5, 0.5), EngagementParams(1 / 60, 30.0, 0.1), WorkloadModel(np.full((10, 2), 0.025), 0.0),
                   observers=[EventRecorder()], driver=driver)


def test_a_domain_that_ignores_a_stopped_motion_is_taken_as_stopped(caplog):
    domain = Poke(honest=False, steps=1)
    session = poke_session(domain, SimulatedDriver(SimulatedDriverOptions(timing="real_time")))
    session.observers.append(StopDuringMotion(session, after_s=0.2))
    result = session.run()
    kinds = [e["event"] for e in events(session)]
    assert kinds.count("motion_stopped") == 1 and kinds.count("attempt") == 1 and domain.executed == 2
    assert result.steps[0].attempts == 1 and result.steps[0].success
    assert "execute returned a result that is not stopped" in caplog.text
    # the attempt done again drew what the stopped one drew: the world's draws were put back
    draws = [e["info"]["draw"] for e in events(session) if e["event"] == "attempt"]
    plain = poke_session(Poke(steps=1), SimulatedDriver(SimulatedDriverOptions(timing="instant")))
    plain.run()
    assert draws == [e["info"]["draw"] for e in events(plain) if e["event"] == "attempt"]


class StoppedOnce(Driver):
    """A robot that cancels the first motion by itself, without holding the run."""

    name = "stopped_once"

    def execute(self, motion):
        if self.stops == 0:
            return MotionOutcome("stopped", "cancelled on the robot's pendant", 0.4, None, "act", time.time())
        return MotionOutcome("done", "", motion.duration, None, "act", time.time())


def test_a_motion_stopped_on_the_robot_side_holds_the_run_until_continue():
    session = poke_session(Poke(steps=1), StoppedOnce())
    held = threading.Event()

    def watch():
        while session.control.stopped_by != "robot":
            time.sleep(0.005)
        held.set()
        time.sleep(0.2)
        assert "motion_stopped" in [e["event"] for e in events(session)]
        assert "attempt" not in [e["event"] for e in events(session)]  # still held: nothing done again
        session.control.resume("monitor")

    threading.Thread(target=watch, daemon=True).start()
    result = session.run()
    assert held.is_set() and result.steps[0].success and result.steps[0].attempts == 1
    log = events(session)
    stop = next(e for e in log if e["event"] == "stop")
    assert (stop["source"], stop["reason"]) == ("robot", "cancelled on the robot's pendant")
    stopped = next(e for e in log if e["event"] == "motion_stopped")
    assert (stopped["source"], stopped["played_s"], stopped["phase"]) == ("robot", 0.4, "act")


def test_a_result_both_stopped_and_successful_is_a_contract_error():
    bad = AttemptResult(True, stopped=True)
    with pytest.raises(PluginContractError, match="both stopped and successful"):
        contract.check_result(bad, "domain 'poke'")


@pytest.mark.slow
def test_without_a_driver_section_a_run_is_the_instant_simulation():
    a, b = feeding(steps=3), feeding(steps=3, driver={"name": "simulated", "options": {"timing": "instant"}})
    assert isinstance(a.driver, SimulatedDriver) and a.driver.options.timing == "auto"
    assert a.run().steps == b.run().steps and events(a) == events(b)


def test_a_driver_section_is_validated_like_the_rest():
    from empc_core.errors import ConfigError

    with pytest.raises(ConfigError, match=r"<test>: driver.options.timing: .*'auto', 'real_time' or 'instant'"):
        build_session(parse_run_config({**FEEDING, "driver": {"name": "simulated", "options": {"timing": "fast"}}}),
                      "<test>")
    with pytest.raises(ConfigError, match=r"<test>: driver.name: unknown driver 'ros3'; registered drivers: ros2, "
                                          r"simulated"):
        build_session(parse_run_config({**FEEDING, "driver": {"name": "ros3"}}), "<test>")


# ---------------------------------------------------------------- resume


@pytest.mark.realtime
def test_a_log_cut_while_a_stopped_motion_was_held_resumes_from_the_safe_state():
    session = feeding(arm=SimulatedDriver(SimulatedDriverOptions(timing="real_time", speed=10.0)))
    session.observers.append(StopDuringMotion(session, after_s=0.3))
    full = session.run()
    log = events(session)
    cut = log[:[e["event"] for e in log].index("motion_stopped") + 1]  # the power went while it was held
    point = ResumePoint.from_events(cut)
    assert point.next_step == 0 and point.cut_attempts == () and point.cut_stopped == cut[-1]
    assert point.cut_answer is not None  # its question was answered: it is not asked again

    driver = Recording(timing="instant")
    again = feeding(arm=driver)
    asked = []
    ask = again.responder.ask
    again.responder.ask = lambda request: asked.append(request.step.index) or ask(request)
    resumed = again.run(resume=point)
    kinds = [e["event"] for e in events(again)]
    assert kinds[:3] == ["session_start", "safe_motion", "motion"]
    first = driver.moves[0][0]
    assert first.skill == "safe" and np.allclose(first.start(), cut[-1]["positions"], atol=1e-9)
    assert 1 not in asked  # step 1's answer came from the log
    assert resumed.steps == full.steps and resumed.metrics == full.metrics


@pytest.mark.realtime
def test_a_log_cut_after_the_stopped_attempt_was_done_again_has_nothing_held():
    session = feeding(arm=SimulatedDriver(SimulatedDriverOptions(timing="real_time", speed=10.0)))
    session.observers.append(StopDuringMotion(session, after_s=0.3))
    session.run()
    log = events(session)
    again = [i for i, e in enumerate(log) if e["event"] == "motion" and e.get("again")][0]
    assert ResumePoint.from_events(log[:again + 1]).cut_stopped is None  # the motion went on after it


def test_a_motion_asked_for_while_the_run_is_stopped_does_not_start_and_the_arm_stays_where_it_was():
    control = RunControl()
    driver = SimulatedDriver(SimulatedDriverOptions(timing="instant"))
    driver.begin_run(DriverRun(control))
    first = driver.run(Motion("poke", ("a", "b"), (("act", line(1.0)),)))
    control.stop("tablet")
    refused = driver.run(Motion("poke", ("a", "b"), (("act", line(1.0)),)))
    assert first.done and refused.stopped and refused.played_s == 0.0
    assert refused.positions == first.positions and refused.joint_names == ("a", "b")
    assert driver.positions(("a", "b")) == first.positions
