"""The loop of one run: plan → confidence → decide → ask → execute → record (``paper-notes`` §5).

The session emits events to its observers; it never draws, prints or sleeps for a UI. Time
advances once per task step; a step takes up to ``1 + τ_r`` attempts and the policy decides
before each. ``g_t`` and ``w_t`` are recorded at the end of each step.

:meth:`Session.run` reads as its named steps: ``_begin`` (streams, plan, estimator), the
take-over of what a cut-short run's log keeps (:mod:`empc_core.resumed`), ``_announce``, then
per task step ``_run_step`` → ``_attempt`` (``_decide``: ``_decision_state``, ``_ask``;
``_move``) and ``_end_step``, and ``_finish``. How a step begins, how its decisions are made
and what comes before a motion are the run's :class:`~empc_core.resumed.FreshRun` (a resumed
run's :class:`~empc_core.resumed.ResumedRun`), never a branch in the step methods. The
events are :mod:`empc_core.events`' records; the optional members of the estimator and the
responder their declared defaults (:mod:`empc_core.estimators.base`,
:mod:`empc_core.capabilities`). Each rule is written once: what an answer does to the person's
state (``_take_answer``, for a run and a resumed run's replay), the retry counts
(:mod:`empc_core.retries`), the ``g_des`` schedule (``_next_g_des``).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Protocol, Sequence

import numpy as np

from . import compat, contract
from .capabilities import DomainCalls, ResponderCalls, is_live
from .control.policy import Decision, DecisionState, Policy
from .control.targets import UnreadTarget, targets_read
from .domain import Answer, Attempt, AttemptResult, Domain, NoAnswer, QueryRequest, QuerySet, TaskPlan, TaskStep
from .drivers.base import Driver, DriverRun
from .drivers.motion import MotionOutcome
from .drivers.simulated import SimulatedDriver
from .estimators.base import AnswerSignal, EstimatorCalls, EstimatorContext
from .events import (ANSWER, ARM_MEASURED, ATTEMPT, DECISION, G_DES_CHANGE, G_DES_SCHEDULE_SKIPPED, GAZE,
                     MOTION, MOTION_STOPPED, PLAN_REVISION, QUERY, SAFE_MOTION, SELF_REPORT, SESSION_END,
                     SESSION_START, STEP_END)
from .errors import ConfigError, RunStopped
from .metrics import Metrics, compute_metrics
from .models import EngagementParams, OpenLoopEngagement, WorkloadModel, WorkloadTracker
from .resume import AnsweredAttempt, ResumePoint
from .resumed import FreshRun, ResumedRun
from .retries import RetryCounts, count_step, step_flags
from .operator_signals import OperatorSignal
from .run_control import RunControl
from .streams import KeyedStream

__all__ = ["Responder", "Observer", "TaskSettings", "UserTargets", "StepRecord", "SessionResult", "Session"]

log = logging.getLogger(__name__)


class Responder(Protocol):
    """Who answers queries: a simulated persona, a browser tablet, a terminal.

    ``ask`` is all a responder must have. Its optional members (``reset(seed)``,
    ``true_engagement(params, queries)``, ``self_report(t)``, ``gaze_share(t, g_des)``, ``live``,
    ``needs_truth``) and their defaults are :class:`~empc_core.capabilities.ResponderBase`'s."""

    def ask(self, request: QueryRequest) -> Answer | NoAnswer | None:
        """The answer to ``request``; ``NoAnswer(reason)`` or ``None`` when none came (the
        attempt runs unassisted). An explanation (``request.query.asks`` False) asks nothing:
        show or say ``request.prompt`` and return an ``Answer`` with value None at once."""


class Observer(Protocol):
    """Receives every session event (a JSON-serialisable dict with an ``"event"`` key, an
    :class:`~empc_core.events.Event` whose types :mod:`empc_core.events` declares; a ``query``
    event carries its :class:`~empc_core.domain.QueryRequest` as ``event.request``). An observer
    that a person follows as the run happens declares ``live = True``."""

    def on_event(self, event: dict[str, Any]) -> None: ...

    def close(self) -> None: ...


@dataclass(frozen=True)
class TaskSettings:
    """``T`` steps, ``τ_r`` retries after a first failure, confidence threshold ``τ_c``."""

    steps: int
    max_retries: int
    tau_c: float


@dataclass
class UserTargets:
    """The user's stated targets: ``g_des``, ``τ_w``, calibrated impacts ``K(q)``, and scripted
    changes of ``g_des`` (``{step: g_des}``, effective from that step's first decision).

    Once the user has chosen a ``g_des`` themselves (:meth:`Session.request_g_des`, e.g. on the
    tablet), later scripted changes are skipped (and logged as ``g_des_schedule_skipped``)
    unless ``schedule_overrides_user``.

    (Formerly ``UserProfile``, a name that now means nothing else: the estimator's saved state
    of a user is its *estimator state*, ``Session.estimator_state``.)"""

    g_des: float
    tau_w: float
    impacts: dict[str, float] = field(default_factory=dict)
    g_des_schedule: dict[int, float] = field(default_factory=dict)
    schedule_overrides_user: bool = False


@dataclass(frozen=True)
class StepRecord:
    """One task step as recorded at its end."""

    t: int
    skill: str
    target: str
    attempts: int
    success: bool
    queries: tuple[str, ...]
    engagement: float
    workload: float
    g_des: float
    tau_w: float


@dataclass
class SessionResult:
    """The steps, the metrics, the estimator's ``g_t`` at the end of every step (``estimates``,
    :class:`~empc_core.estimators.Estimate`; empty when the estimator gives none) and what it
    learned of the user (``profile``, for the next session; ``None`` when it keeps none)."""

    steps: list[StepRecord]
    metrics: Metrics
    profile: dict[str, Any] | None = None
    estimates: list[Any] = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        """Per-step arrays, each shape (T,)."""
        return {
            "engagement": np.array([s.engagement for s in self.steps]),
            "workload": np.array([s.workload for s in self.steps]),
            "g_des": np.array([s.g_des for s in self.steps]),
            "tau_w": np.array([s.tau_w for s in self.steps]),
            "success": np.array([s.success for s in self.steps]),
        }


@dataclass
class _Run:
    """What one run carries from step to step: its plan and predictions, the person's state
    (true engagement, the estimator of ``g_t``, the workload window), the targets in force, the
    records so far and how its steps begin and its decisions are made
    (:class:`~empc_core.resumed.FreshRun`, or :class:`~empc_core.resumed.ResumedRun`). ``engagement`` is the estimator itself (``state``, ``value``, ``observe``), ``estimator``
    its optional members as the session calls them, ``responder`` the responder's."""

    plan: Any
    skills: list[str]
    predicted: list[float | None]
    truth: Any
    engagement: Any
    estimator: EstimatorCalls
    responder: ResponderCalls
    gaze_share: Callable[[int, float], tuple[int, int] | None]
    replay: FreshRun
    workload: WorkloadTracker
    g_des: float
    tau_w: float
    policy_rng: np.random.Generator
    emit: bool
    keep_world: bool  # a stopped attempt is done again with the same draws
    unread_g: UnreadTarget | None
    unread_w: UnreadTarget | None
    user_chose: bool = False
    query_id: int = 0
    records: list[StepRecord] = field(default_factory=list)
    estimates: list[Any] = field(default_factory=list)
    retry_counts: RetryCounts = field(default_factory=dict)
    planned_queries: dict[tuple, Any] = field(default_factory=dict)
    offered_queries: dict[tuple, Any] = field(default_factory=dict)  # (set, offered names) -> (set, QuerySet)


@dataclass
class _Step:
    """One task step while it runs: the queries answered, its attempts, its decisions
    ``(attempt, confidence, forced, query)`` and, of the step a cut interrupted, the attempts
    the log has done and the next attempt's logged answer."""

    step: TaskStep
    asked: list[str] = field(default_factory=list)
    attempts: int = 0
    success: bool = False
    first_r: int = 0
    replay: AnsweredAttempt | None = None
    decisions: list[tuple[int, float, bool, Any]] = field(default_factory=list)


def _open_loop(context: EstimatorContext) -> OpenLoopEngagement:
    return OpenLoopEngagement(context.params)


class Session:
    """One run of a domain with a policy and a responder.

    Attributes:
        domain_label: how errors name the domain (``build_session`` adds its plugin).
        control: Stop / Continue of the run (:class:`~.run_control.RunControl`); the session
            holds at its checkpoints, before each decision and each motion, while stopped,
            and tells the driver and the domain at once (``Driver.on_stop`` / ``on_continue``,
            then ``Domain.on_stop`` / ``on_continue``).
        driver: who carries out the domain's motions (:mod:`empc_core.drivers`; default the
            ``simulated`` driver, instant unless the run is live). A motion it stops makes the
            attempt *stopped*: logged as ``motion_stopped``, neither a success nor a failure, held
            until Continue, then done again from the domain's safe state (``Domain.safe_motion``).
        live: whether a person follows the run as it happens (a simulated arm then moves in
            real time); None (the default): when the responder or an observer says ``live``.
        require_stop_device: whether the run may move only while a stop device (the
            participant's tablet) is connected, after the person pressed Start
            (:mod:`empc_core.safety`; ``None``: when the responder is the tablet).
        estimator_state: what an estimator learned of this user in an earlier session (its
            ``profile()``, e.g. ``empc run --estimator-state``), handed to the estimator at the
            start of every run; None: it starts from its prior.

    ``estimator`` builds the run's estimator of ``g_t`` from an
    :class:`~empc_core.estimators.EstimatorContext` (default: the open-loop model). Deprecated
    and still accepted: ``engagement_estimator`` (a factory of the engagement parameters alone)
    and ``user_profile`` (now ``estimator_state``).
    """

    def __init__(
        self,
        domain: Domain,
        policy: Policy,
        responder: Responder,
        task: TaskSettings,
        user: UserTargets,
        engagement: EngagementParams,
        workload: WorkloadModel,
        observers: Sequence[Observer] = (),
        seed: int = 0,
        engagement_estimator: Callable[[EngagementParams], Any] | None = None,
        estimator: Callable[[EstimatorContext], Any] | None = None,
        user_profile: dict[str, Any] | None = None,
        driver: Driver | None = None,
        *,
        estimator_state: dict[str, Any] | None = None,
    ):
        self.domain = domain
        # whether the domain may leave an interaction type out at a step (Domain.offers)
        self._offers_some = isinstance(domain, Domain) and type(domain).offers is not Domain.offers
        self.policy = policy
        self.responder = responder
        self.task = task
        self.user = user
        self.engagement_params = engagement
        self.workload_model = workload
        self.observers = list(observers)
        self.seed = seed
        self.queries = domain.queries.with_impacts(user.impacts)
        if estimator is None and engagement_estimator is not None:
            compat.warn_old("Session(engagement_estimator=f)")
            legacy = engagement_estimator
            estimator = lambda context: legacy(context.params)  # noqa: E731
        self._estimator: Callable[[EstimatorContext], Any] = estimator if estimator is not None else _open_loop
        if user_profile is not None:
            compat.warn_old("Session(user_profile=...)")
            estimator_state = user_profile if estimator_state is None else estimator_state
        self.estimator_state = estimator_state
        self._g_des_request: float | None = None
        # where the person looks, at each step's end: (frames on a task target, frames), e.g. the
        # study's camera (empc_core.gaze); None: the responder's own gaze_share, if it has one
        self.gaze_share: Callable[[int, float], tuple[int, int] | None] | None = None
        self._world = KeyedStream("world")
        self._plan_stream = KeyedStream("plan")
        self._policy_stream = KeyedStream("policy")
        self.driver: Driver = driver if driver is not None else SimulatedDriver()
        self.live: bool | None = None
        self.control = RunControl()
        self.control.add_listener(self._tell_driver)  # the arm first: it stops before anyone else hears
        self.control.add_listener(self._tell_domain)
        self._early_stop = ""  # the source of the stop the session made at a run's early end (_end_early)
        # whether the run holds while nobody can press Stop (empc_core.safety); None: when the
        # responder is the participant's tablet. Whoever serves the stop device watches it.
        self.require_stop_device: bool | None = None
        self.domain_label = contract.domain_label(domain)
        # the domain's optional members (its own or Domain's defaults), made anew at every run
        self._hooks = DomainCalls.of(domain)

    @property
    def user_profile(self) -> dict[str, Any] | None:
        """Deprecated: :attr:`estimator_state`."""
        compat.warn_old("Session.user_profile")
        return self.estimator_state

    @user_profile.setter
    def user_profile(self, value: dict[str, Any] | None) -> None:
        compat.warn_old("Session.user_profile")
        self.estimator_state = value

    def _tell_driver(self, kind: str, source: str) -> None:
        (self.driver.on_stop if kind == "stop" else self.driver.on_continue)(source)

    def _tell_domain(self, kind: str, source: str) -> None:
        (self._hooks.on_stop if kind == "stop" else self._hooks.on_continue)(source)

    def request_g_des(self, g_des: float) -> None:
        """Change ``g_des`` from the next decision on (e.g. a slider on the tablet)."""
        if not 0.0 <= g_des <= 1.0:
            raise ValueError(f"g_des must lie in [0, 1], got {g_des}")
        self._g_des_request = float(g_des)

    def _emit(self, event: dict[str, Any]) -> None:
        for obs in self.observers:
            obs.on_event(event)

    def run(self, seed: int | None = None, resume: "ResumePoint | None" = None) -> SessionResult:
        """Run the task once; ``seed`` (default: the session's) seeds every random draw.

        ``resume`` (:class:`~empc_core.resume.ResumePoint`, read from the log of a run that was
        cut short) keeps that run's finished steps and goes on from its first unfinished one,
        with its seed, engagement, workload history and ``g_des``. The driver is told of the
        run's start and of its end, however it ends, and then the domain (``Domain.end_run``)."""
        if self.require_stop_device and not self.control.guarded:
            raise ConfigError(f"{self.domain_label}: safety.require_stop_device is true, and no stop device watches "
                              "this run: serve the participant's tablet (responder: tablet, or --ui)")
        live = self.live if self.live is not None else any(is_live(x) for x in (self.responder, *self.observers))
        hooks = self._hooks = DomainCalls.of(self.domain)
        robot = hooks.robot
        if robot and self.driver.needs_robot:  # (a driver of a real arm: its model)
            from .plugins import load_robot

            self.driver.use_robot(load_robot(str(robot)), hooks.robot_home)
        if self._early_stop:  # the last run ended early, held by the session's final stop: this one starts anew
            self.control.release(self._early_stop)
            self._early_stop = ""
        self.driver.ended_by = ""
        self.driver.begin_run(DriverRun(self.control, bool(live)))
        self.driver.ended_by = _UNFINISHED  # until the run reaches its end: an end before it moves nothing
        ended_well = False
        try:
            hooks.use_driver(self.driver)
            result = self._run(seed, resume)
            self.driver.ended_by = ""
            ended_well = True
            return result
        except BaseException as exc:  # the arm is held, and the driver hears why before the end
            self.driver.ended_by = self._end_early(exc)
            raise
        finally:
            try:
                self.driver.end_run()
            finally:
                self._end_domain_run(hooks, ended_well)

    def _run(self, seed: int | None, resume: "ResumePoint | None") -> SessionResult:
        """The run as its named steps: begin, resume what a cut left, announce, each task step,
        finish."""
        run = self._begin(seed, resume)
        try:
            run.replay.take_over(run)
            self._follow_plan(run)
            self._announce(run, resume)
            try:
                while len(run.records) < len(run.plan):  # (an answer may revise the steps still to come)
                    self._run_step(run, run.plan[len(run.records)])
            except RunStopped:  # ended from outside: what was pressed until then is logged still
                if run.emit:
                    t = run.plan[min(len(run.records), len(run.plan) - 1)].index
                    self.control.log_pending("end", t, 0, self._emit)
                raise
            return self._finish(run)
        except RunStopped:
            raise
        except BaseException as exc:  # Ctrl-C, SIGTERM, an error: the arm is held first, then it is logged
            try:
                self._end_early(exc)
            finally:  # (logged even when a second Ctrl-C reaches a listener of that stop)
                if run.emit:
                    t = run.plan[min(len(run.records), len(run.plan) - 1)].index
                    try:
                        self.control.log_pending("end", t, 0, self._emit)
                    except Exception:  # (the log itself may be what failed): the first exception is the one raised
                        log.exception("session: the stop at the run's early end could not be logged")
            raise

    def _end_domain_run(self, hooks: DomainCalls, ended_well: bool) -> None:
        """The domain's ``end_run``, after the driver's (e.g. the camera's run ends: nothing of
        the run goes on). A plugin's error there is the run's error after a run that ended well;
        after one that ended early it is logged, and what ended the run (a Ctrl-C with its exit
        status, say) is the one raised."""
        try:
            hooks.end_run()
        except Exception:
            if ended_well:
                raise
            log.exception("session: %s's end_run failed after the run ended early", self.domain_label)

    def _end_early(self, exc: BaseException) -> str:
        """The run ends before its last step by ``exc``: it is stopped (a motion in progress is
        stopped where it is, and the driver, the domain, the tablet and the monitor hear it, as
        at a Stop) unless it was ended from outside (:class:`RunStopped`: whoever closed it held
        it). The stop is final: no Continue takes it back, and it holds until this session's
        next run starts (:meth:`RunControl.release`). Returns why, in words
        (:attr:`Driver.ended_by`)."""
        try:
            why = _ended_by(exc)
            if isinstance(exc, RunStopped) and self.control.stopped_by == "operator" and self.control.reason:
                why = self.control.reason  # (run --ui: the views closed it on Ctrl-C or SIGTERM)
        except Exception:  # (an exception that cannot say what it is)
            why = f"an error: {type(exc).__name__}"
        if not isinstance(exc, RunStopped) and not self._early_stop:
            source = "operator" if isinstance(exc, KeyboardInterrupt) else "error"
            self._early_stop = source  # (before the listeners run: a second Ctrl-C among them changes nothing)
            if not self.control.stop(source, why, final=True):
                self._early_stop = ""  # (held already, by someone else: their hold stays)
        return why

    # -- the run's named steps ---------------------------------------------------------------

    def _begin(self, seed: int | None, resume: "ResumePoint | None") -> "_Run":
        """Seed every stream, reset the policy and the responder, ask the domain for its plan and
        its predicted confidences and build the run's estimator of ``g_t``."""
        if resume is not None:
            if seed is not None and seed != resume.seed:
                raise ValueError(f"resume: the log's run has seed {resume.seed}, not {seed}")
            seed = resume.seed
        if seed is not None:
            self.seed = seed
        policy_rng = self._policy_stream.stream(self.seed)
        self.policy.reset(self.seed)
        responder = ResponderCalls.of(self.responder)
        responder.reset(self._world.seed_for(self.seed, -1) >> 64)
        who = self.domain_label
        plan = contract.check_plan(self.domain.task_plan(self._plan_stream.stream(self.seed)), who)
        predicted = [contract.check_prediction(self.domain.confidence_model.predict(s), who, s.index) for s in plan]
        truth = responder.true_engagement(self.engagement_params, self.queries)
        engagement = self._estimator(EstimatorContext(self.engagement_params, self.queries, truth,
                                                      self.estimator_state, self.seed))
        # a target the policy says it does not read reaches it as a value that refuses every use
        reads = targets_read(self.policy)
        return _Run(
            plan=plan, skills=[s.skill for s in plan], predicted=predicted, truth=truth, engagement=engagement,
            estimator=EstimatorCalls.of(engagement), responder=responder,
            gaze_share=self.gaze_share if self.gaze_share is not None else responder.gaze_share,
            replay=FreshRun(self) if resume is None else ResumedRun(self, resume),
            workload=WorkloadTracker(self.workload_model), g_des=self.user.g_des, tau_w=self.user.tau_w,
            policy_rng=policy_rng, emit=bool(self.observers),
            keep_world=bool(self.observers) or self.driver.interruptible,
            unread_g=None if "g_des" in reads else UnreadTarget("g_des", self.policy.name, reads),
            unread_w=None if "tau_w" in reads else UnreadTarget("tau_w", self.policy.name, reads),
        )

    def _follow_plan(self, run: "_Run") -> None:
        """Tell the domain the plan the run follows (``Domain.follow_plan``)."""
        self._hooks.follow_plan(tuple(run.plan))

    def _revise(self, run: "_Run", steps: Sequence[TaskStep]) -> None:
        """Follow a revision of the plan from step ``steps[0].index`` on: the steps, their skills
        and their predicted confidences (the session's, a resumed run's replay alike)."""
        at = len(run.plan) - len(steps)
        plan = list(run.plan[:at]) + list(steps)
        run.plan = contract.check_plan(TaskPlan(plan, self.domain.skills), self.domain_label)
        run.skills = [x.skill for x in run.plan]
        run.predicted = run.predicted[:at] + [
            contract.check_prediction(self.domain.confidence_model.predict(x), self.domain_label, x.index) for x in steps]

    def _on_answer(self, run: "_Run", s: "_Step", r: int, query: Any, answer: Answer, attempt: Attempt,
                   query_id: int) -> None:
        """Every answer reaches the domain (``Domain.on_answer``); a revision it returns (only an
        interaction of effect ``plan`` or ``parameter`` may) is logged as ``plan_revision``
        and followed from the current step on: the coming attempt runs with the current step
        as revised."""
        at = len(run.records)  # the current step's place in the plan
        remaining = tuple(run.plan[at:])
        revision = contract.check_revision(self._hooks.on_answer(query, answer, attempt, remaining), query, remaining,
                                           self.domain.skills, self.domain_label)
        if revision is None:
            return
        steps = list(revision.steps)
        self._revise(run, steps)
        s.step = attempt.step = run.plan[at]
        self._follow_plan(run)
        if run.emit:
            self._emit(PLAN_REVISION.make(t=s.step.index, attempt=r, query=query.name, query_id=query_id,
                                          effect=query.effect, reason=revision.reason,
                                          steps=[_step_event(x) for x in steps], targets=[x.target for x in run.plan],
                                          **({"details": revision.details} if revision.details else {})))

    def _announce(self, run: "_Run", resume: "ResumePoint | None") -> None:
        """The ``session_start`` event: the plan, the targets and the query set."""
        if not run.emit:
            return
        robot, home = self._hooks.robot, self._hooks.robot_home
        self._emit(SESSION_START.make(
            seed=self.seed, domain=self.domain.name, policy=self.policy.name, T=len(run.plan), g_des=run.g_des,
            tau_w=run.tau_w, skills=run.skills, targets=[s.target for s in run.plan],
            queries=[q.name for q in self.queries], engagement_only=[q.name for q in self.queries if q.engagement_only],
            interactions={q.name: {"form": q.form, "effect": q.effect} for q in self.queries},
            **({"robot": str(robot)} if robot else {}),
            **({"robot_home": [float(x) for x in home]} if robot and home is not None else {}),
            **({"resumed_at_step": resume.next_step} if resume is not None else {})))

    def _run_step(self, run: "_Run", step: TaskStep) -> None:
        """One task step: up to ``1 + τ_r`` attempts, each decided before it runs, until one
        succeeds; then the step's retry count and its record."""
        s = _Step(step, **run.replay.cut_step(step))
        for r in range(s.first_r, s.first_r if s.success else self.task.max_retries + 1):
            if self._attempt(run, s, r):
                break
        count_step(run.retry_counts, step.skill, *step_flags(s.decisions, self.task.tau_c))
        self._end_step(run, s)

    def _attempt(self, run: "_Run", s: "_Step", r: int) -> bool:
        """Attempt ``r`` of a step: hold while stopped, perceive, decide and ask (or take what a
        cut-short run logged: ``run.replay``), move. True when it succeeded."""
        step, t, who, emit = s.step, s.step.index, self.domain_label, run.emit
        self.control.checkpoint("decision", t, r, self._emit if emit else None)
        # Common random numbers: the world draws the same per (seed, step, attempt) whatever the
        # policy does, so methods are compared on equal footing.
        world = self._world.stream(self.seed, t, r)
        attempt = contract.check_attempt(self.domain.prepare_attempt(step, r, world), who)
        confidence = contract.check_confidence(self.domain.confidence_model.confidence(attempt, world), who)
        decision, answer = run.replay.decide(run, s, r, attempt, confidence)
        step = s.step  # (as an answer may have revised it)
        s.decisions.append((r, confidence, decision.forced, decision.query))
        result = self._move(run, s, r, attempt, answer, world)
        s.attempts = r + 1
        self._log_measured(t, r, emit)
        if emit:
            self._emit(ATTEMPT.make(t=t, attempt=r, skill=step.skill, target=step.target, success=result.success,
                                    assisted=result.used_answer, reason=result.reason,
                                    **({"info": result.info} if result.info else {})))
        if result.success:
            s.success = True
        return result.success

    def _log_measured(self, t: int, r: int, emit: bool) -> None:
        """The arm's joint states the driver measured during the attempt (``arm_measured``);
        nothing with a driver that measures none (the simulated arm)."""
        names, samples = self.driver.take_measured()
        if emit and samples:
            self._emit(ARM_MEASURED.make(t=t, attempt=r, joint_names=list(names), samples=[
                [round(float(at), 3), [round(float(x), 5) for x in q]] for at, q in samples]))

    def _offered(self, run: "_Run", queries: QuerySet, step: TaskStep) -> QuerySet:
        """``queries`` without the interaction types the domain does not offer at ``step``; the
        same object while it offers them all (a policy remembers what it computed per set)."""
        kept = tuple(q for q in queries if self.domain.offers(q, step))
        if len(kept) == len(queries):
            return queries
        key = (id(queries), tuple(q.name for q in kept))
        known = run.offered_queries.get(key)
        if known is None or known[0] is not queries:
            known = run.offered_queries[key] = (queries, QuerySet(kept))
        return known[1]

    def _decision_state(self, run: "_Run", t: int, r: int, confidence: float,
                        step: TaskStep | None = None) -> DecisionState:
        """What the policy decides from: the engagement it plans with (the estimator's model,
        with its impacts ``K(q)``, when it has one), the interaction types the domain offers at
        ``step`` (:meth:`~empc_core.domain.Domain.offers`), the workload history and the targets."""
        queries, decay = self.queries, self.engagement_params.step_decay
        model = run.estimator.planning()
        if model is None:
            eng_state = run.engagement.state
        else:  # the estimator's model: E-MPC plans with it (the estimator's state is not read)
            eng_state, decay = model.state, model.step_decay
            if model.impacts is not None:
                key = tuple(sorted(model.impacts.items()))
                queries = run.planned_queries.get(key)
                if queries is None:
                    queries = run.planned_queries[key] = self.queries.with_impacts(model.impacts)
        if step is not None and self._offers_some:
            queries = self._offered(run, queries, step)
        return DecisionState(
            t=t, T=len(run.plan), attempt=r, skills=run.skills, confidence=confidence,
            predicted_confidence=run.predicted[t:],
            queries=queries, engagement=eng_state, step_decay=decay,
            workload=self.workload_model, history=run.workload.history(),
            g_des=run.g_des if run.unread_g is None else run.unread_g,
            tau_w=run.tau_w if run.unread_w is None else run.unread_w, tau_c=self.task.tau_c,
            tau_r=self.task.max_retries, rng=run.policy_rng, explain=run.emit,
            retry_counts=run.retry_counts,
        )

    def _decide(self, run: "_Run", s: "_Step", r: int, attempt: Attempt,
                confidence: float) -> tuple[Decision, Answer | None]:
        """Attempt ``r``'s decision made now: ``g_des`` for it, the policy's decision, the
        question asked; the decision and the task-assistive answer (or None)."""
        t = s.step.index
        # (nothing to change without a request or a scripted change at the step's first attempt)
        if self._g_des_request is not None or (r == 0 and t in self.user.g_des_schedule):
            run.g_des, run.user_chose = self._next_g_des(run.g_des, t, r, run.user_chose, run.emit)
        state = self._decision_state(run, t, r, confidence, s.step)
        decision = self.policy.decide(state)
        return decision, self._ask(run, s, r, decision, state, attempt)

    def _ask(self, run: "_Run", s: "_Step", r: int, decision: Decision, state: DecisionState,
             attempt: Attempt) -> Answer | None:
        """Log the decision and, when it asks, show the query, wait for the reply and take the
        answer into the engagement, its estimator and the workload; the task-assistive answer,
        the one the attempt uses, or None."""
        step = s.step
        self._log_decision(run, s, r, decision, state, attempt)
        query = decision.query
        if query is None:
            return None
        run.query_id += 1
        request = self._request(run, s, r, query, attempt)
        reply = self._reply(run, s, r, query, request)
        self._take_answer(run, query, AnswerSignal(
            t=step.index, query=self.queries.get(query.name), answered=reply is not None,
            response_time_s=reply.response_time_s if reply is not None else None,
            correct=reply.correct if reply is not None else None,
            n_options=len(request.options) if request.options else None,
            could_lapse=query.asks and not decision.forced and not query.is_task_assistive(step.skill)))
        if reply is None:
            return None
        s.asked.append(query.name)
        self._on_answer(run, s, r, query, reply, attempt, run.query_id)
        return reply if query.is_task_assistive(step.skill) else None

    def _log_decision(self, run: "_Run", s: "_Step", r: int, decision: Decision, state: DecisionState,
                      attempt: Attempt) -> None:
        """The ``decision`` event: what the policy decided from ``state`` and why (carrying
        ``attempt``'s observation to the observers)."""
        if run.emit:
            self._emit(DECISION.make(
                t=s.step.index, attempt=r, skill=s.step.skill, confidence=state.confidence,
                query=decision.query.name if decision.query else None, forced=decision.forced, g_des=run.g_des,
                tau_w=run.tau_w, engagement_before=state.g_now, workload_before=state.workload_now,
                **({"explanation": decision.explanation} if decision.explanation else {}),
                observation=attempt.observation))

    def _request(self, run: "_Run", s: "_Step", r: int, query: Any, attempt: Attempt) -> QueryRequest:
        """The domain's content for ``query`` at ``attempt``, checked, and its ``query`` event
        (which carries the request to the observers)."""
        who = self.domain_label
        request = contract.check_request(self._hooks.interaction_request(query, attempt), query, who)
        if run.responder.needs_truth:
            contract.check_truth(request, who)
        if run.emit:
            image = request.image  # (None, or an (H, W[, 3]) array: contract.check_request)
            self._emit(QUERY.make(
                t=s.step.index, attempt=r, query=query.name, query_id=run.query_id, prompt=request.prompt,
                form=query.form, effect=query.effect, options=request.options,
                task_assistive=query.is_task_assistive(s.step.skill),
                **({"image_size": [int(image.shape[1]), int(image.shape[0])]} if image is not None else {}),
                **({"subject": request.subject} if request.subject else {}), request=request))
        return request

    def _reply(self, run: "_Run", s: "_Step", r: int, query: Any, request: QueryRequest) -> Answer | None:
        """The responder's answer to ``request`` (None when none came) and its ``answer``
        event."""
        reply = self.responder.ask(request)
        details = (reply.details if reply is not None else None) or {}
        missed = reply.reason if isinstance(reply, NoAnswer) else None
        if missed is not None:
            reply = None
        if run.emit:
            self._emit(ANSWER.make(
                t=s.step.index, attempt=r, query=query.name, query_id=run.query_id, answered=reply is not None,
                **({"reason": missed} if missed else {}),
                **({"source": reply.source, "value": reply.value, "response_time_s": reply.response_time_s,
                    "correct": reply.correct} if reply is not None else {}),
                **({"details": details} if details else {})))
        return reply

    def _take_answer(self, run: "_Run", query: Any, signal: AnswerSignal) -> None:
        """The one rule for what a query does to the person's state, in a run and in a resumed
        run's replay alike: an answered ``query`` adds ``q = [q_d, q_rd]`` to this step's
        workload and moves the true engagement; the estimator observes ``signal`` (answered or
        not) or, without a signal model, the engagement moves by the query's impact ``K(q)``."""
        if signal.answered:
            if run.truth is not None:
                run.truth.observe(signal.t, query.name)
            run.workload.add((query.q_d, query.q_rd))
        run.estimator.observe_answer(signal)

    def _move(self, run: "_Run", s: "_Step", r: int, attempt: Attempt, answer: Answer | None,
              world: Any) -> AttemptResult:
        """Hold while stopped, then carry the attempt out (with ``answer``, the task-assistive
        one); a stopped motion is held and done again (:meth:`_again_after_stop`)."""
        step, t, emit, driver = s.step, s.step.index, run.emit, self.driver
        self.control.checkpoint("motion", t, r, self._emit if emit else None)
        run.replay.before_motion(run, s, r, attempt)  # (a resumed run: a motion held at the cut)
        if emit:
            self._emit(MOTION.make(t=t, attempt=r, skill=step.skill, target=step.target, assisted=answer is not None))
        world_state = world.bit_generator.state if run.keep_world else None
        stops = driver.stops
        result = contract.check_result(self.domain.execute(attempt, answer, world), self.domain_label)
        if result.stopped or driver.stops != stops:
            result = self._again_after_stop(result, attempt, answer, world, world_state, step, t, r, emit)
        return result

    def _end_step(self, run: "_Run", s: "_Step") -> None:
        """A step's end: the self-report, the estimator's ``g_t``, the step's record (``g_t``:
        the true engagement when the responder has one) and the next step's workload window."""
        t = s.step.index
        report = run.responder.self_report(t)
        if report is not None:
            if run.emit:
                self._emit(SELF_REPORT.make(t=t, value=report))
            run.estimator.observe_report(t, report)
        seen = run.gaze_share(t, run.g_des)
        if seen is not None:  # where the person looked during the step: (frames on a task target, frames)
            if run.emit:
                self._emit(GAZE.make(t=t, on_target=int(seen[0]), frames=int(seen[1])))
            run.estimator.observe_gaze(t, int(seen[0]), int(seen[1]), run.g_des)
        est = run.estimator.estimate(t)
        record = StepRecord(
            t=t, skill=s.step.skill, target=s.step.target, attempts=s.attempts, success=s.success,
            queries=tuple(s.asked),
            engagement=float(run.truth.value(t) if run.truth is not None else run.engagement.value(t)),
            workload=min(1.0, max(0.0, run.workload.current())), g_des=run.g_des, tau_w=run.tau_w,
        )
        run.records.append(record)
        if est is not None:
            run.estimates.append(est)
        if run.emit:
            self._emit(STEP_END.make(record.__dict__, queries=list(record.queries),
                                     **({} if est is None else {"estimate": est.mean, "estimate_sd": est.sd,
                                                                "estimate_lo": est.lo, "estimate_hi": est.hi})))
        run.workload.advance()

    def _finish(self, run: "_Run") -> SessionResult:
        """The run's metrics over its records, what the estimator learned, ``session_end``."""
        records = run.records
        result = SessionResult(records, compute_metrics(
            engagement=np.array([s.engagement for s in records]),
            workload=np.array([s.workload for s in records]),
            g_des=np.array([s.g_des for s in records]),
            tau_w=np.array([s.tau_w for s in records]),
            success=np.array([s.success for s in records]),
        ), run.estimator.profile(), run.estimates)
        if run.emit:
            self.control.checkpoint("end", len(run.plan), 0, self._emit, hold=False)
            self._emit(SESSION_END.make(metrics=result.metrics.as_dict()))
        return result

    def _again_after_stop(self, result: AttemptResult, attempt: Attempt, answer: Answer | None, world: Any,
                          world_state: Any, step: TaskStep, t: int, r: int, emit: bool) -> AttemptResult:
        """The attempt after its motion was stopped: log it (``motion_stopped``), hold until
        Continue, bring the arm to the domain's safe state and do the attempt again (with the
        world's draws as they were before it) until it is not stopped. A stopped attempt is
        neither a success nor a failure and uses no retry."""
        driver, control, who = self.driver, self.control, self.domain_label
        while True:
            outcome = result.motion if result.stopped else driver.last_outcome
            if not result.stopped:
                log.warning("%s: the driver stopped the motion of step %d, attempt %d, but execute returned a result "
                            "that is not stopped; it is taken as stopped (return AttemptResult.stopped_motion)", who, t, r)
            if outcome is None:
                outcome = MotionOutcome("stopped", result.reason or "stopped", ended_at=time.time())
            if not control.stopped:  # stopped on the robot's side, or Continue came first: hold all the same
                control.stop("robot", outcome.reason or "the motion was stopped")
            if emit:
                control.checkpoint("motion", t, r, self._emit, hold=False)  # the press, then what it stopped
                self._emit(MOTION_STOPPED.make(t=t, attempt=r, skill=step.skill, target=step.target,
                                               source=control.stopped_by, reason=outcome.reason, **outcome.as_event()))
            control.checkpoint("motion", t, r, self._emit if emit else None)  # held until Continue
            again = self._to_safe_state(attempt, step, t, r, outcome, emit)
            if again is not None:  # stopped on the way to the safe state: hold again, from where it is now
                result = AttemptResult.stopped_motion(again)
                continue
            if world_state is not None:
                world.bit_generator.state = world_state
            if emit:
                self._emit(MOTION.make(t=t, attempt=r, skill=step.skill, target=step.target,
                                       assisted=answer is not None, again=True))
            stops = driver.stops
            result = contract.check_result(self.domain.execute(attempt, answer, world), who)
            if not (result.stopped or driver.stops != stops):
                return result

    def _to_safe_state(self, attempt: Attempt, step: TaskStep, t: int, r: int, stopped: MotionOutcome,
                       emit: bool) -> MotionOutcome | None:
        """Move to the domain's safe state (``Domain.safe_motion``) from where ``stopped`` left
        the arm; the outcome when that motion was stopped in turn, else None. A safe motion the
        arm could not make holds the run until Continue."""
        here = self.driver.live_positions(stopped.joint_names) if stopped.joint_names else None
        if here is not None:  # where the arm is now (it may have moved since it stopped: a drop, a hand)
            stopped = dataclasses.replace(stopped, positions=here)
        motion = self._hooks.safe_motion(attempt, stopped)
        if motion is None:
            return None
        if emit:
            self._emit(SAFE_MOTION.make(t=t, attempt=r, skill=step.skill, target=step.target,
                                        duration_s=round(motion.duration, 3)))
        back = self.driver.run(motion)
        if back.stopped:
            return back
        if back.failed:
            self.control.stop("robot", f"the arm did not reach the safe state ({back.reason}); bring it to its "
                                       "home pose, then press Continue")
            self.control.checkpoint("motion", t, r, self._emit if emit else None)
        return None

    def _next_g_des(self, g_des: float, t: int, r: int, user_chose: bool, emit: bool) -> tuple[float, bool]:
        """``g_des`` for the decision before attempt ``r`` of step ``t``, and whether the user
        has chosen one: the user's latest choice and the step's scripted change, by the rule of
        :class:`UserTargets`."""
        scheduled = self.user.g_des_schedule.get(t) if r == 0 else None
        requested, self._g_des_request = self._g_des_request, None
        if self.user.schedule_overrides_user:
            if requested is not None:
                g_des, user_chose = self._set_g_des(requested, t, "user", emit), True
            if scheduled is not None:
                g_des = self._set_g_des(scheduled, t, "schedule", emit)
            return g_des, user_chose
        if scheduled is not None:
            if user_chose or requested is not None:
                if emit:
                    self._emit(G_DES_SCHEDULE_SKIPPED.make(
                        t=t, g_des=scheduled, kept=requested if requested is not None else g_des,
                        reason="the user's own choice wins (user.schedule_overrides_user: false)"))
            else:
                g_des = self._set_g_des(scheduled, t, "schedule", emit)
        if requested is not None:
            g_des, user_chose = self._set_g_des(requested, t, "user", emit), True
        return g_des, user_chose

    def _set_g_des(self, value: float, t: int, source: str, emit: bool) -> float:
        if emit:
            self._emit(G_DES_CHANGE.make(t=t, g_des=value, source=source))
        return value


def __getattr__(name: str) -> Any:  # the former names of compat.OLD_NAMES (UserProfile)
    return compat.old_attribute(__name__, name)


_UNFINISHED = "the run did not reach its end"
""":attr:`Driver.ended_by <empc_core.drivers.base.Driver.ended_by>` while a run is in progress."""


def _ended_by(exc: BaseException) -> str:
    """Why a run ended before its last step, in words (:attr:`Driver.ended_by
    <empc_core.drivers.base.Driver.ended_by>`): the operator's signal (Ctrl-C, SIGTERM:
    :mod:`empc_core.operator_signals`), the run closed from outside, or an exception."""
    if isinstance(exc, OperatorSignal):
        return exc.reason
    if isinstance(exc, KeyboardInterrupt):
        return "Ctrl-C in the terminal"
    if isinstance(exc, RunStopped):
        return "the run was ended from outside"
    return f"an error: {type(exc).__name__}: {exc}"


def _step_event(step: TaskStep) -> dict[str, Any]:
    """A step as a ``plan_revision`` event lists it (JSON)."""
    return {"t": step.index, "skill": step.skill, "target": step.target, "info": dict(step.info)}

