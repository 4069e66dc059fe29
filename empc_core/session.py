"""The loop of one run: plan → confidence → decide → ask → execute → record (``paper-notes`` §5).

The session emits events to its observers; it never draws, prints or sleeps for a UI. Time
advances once per task step; a step takes up to ``1 + τ_r`` attempts and the policy decides
before each. ``g_t`` and ``w_t`` are recorded at the end of each step.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Protocol, Sequence

import numpy as np

from . import contract
from .control.policy import Decision, DecisionState, Policy
from .control.targets import UnreadTarget, targets_read
from .domain import Answer, Attempt, AttemptResult, Domain, NoAnswer, QueryRequest, TaskStep
from .drivers.base import Driver, DriverRun
from .drivers.motion import MotionOutcome
from .drivers.simulated import SimulatedDriver
from .estimators.base import AnswerSignal, EstimatorContext
from .metrics import Metrics, compute_metrics
from .models import EngagementParams, OpenLoopEngagement, WorkloadModel, WorkloadTracker
from .resume import ResumePoint
from .run_control import RunControl
from .streams import KeyedStream

__all__ = ["Responder", "Observer", "TaskSettings", "UserProfile", "StepRecord", "SessionResult", "Session"]

log = logging.getLogger(__name__)


class Responder(Protocol):
    """Who answers queries: a simulated persona, a browser tablet, a terminal.

    A responder with randomness of its own may also define ``reset(seed: int)``; the session
    calls it at the start of every run so that a run depends on its seed alone. A simulated
    responder may define ``true_engagement(params, queries)`` (the person's true engagement,
    :class:`~empc_core.models.true_user.TrueEngagement`: the session records it as ``g_t`` and
    updates it with every answer) and ``self_report(t)`` (a self-reported ``g_t`` or ``None``,
    asked at the end of every step)."""

    def ask(self, request: QueryRequest) -> Answer | NoAnswer | None:
        """The answer to ``request``; ``NoAnswer(reason)`` or ``None`` when none came (the
        attempt runs unassisted)."""


class Observer(Protocol):
    """Receives every session event (a JSON-serialisable dict with an ``"event"`` key)."""

    def on_event(self, event: dict[str, Any]) -> None: ...

    def close(self) -> None: ...


@dataclass(frozen=True)
class TaskSettings:
    """``T`` steps, ``τ_r`` retries after a first failure, confidence threshold ``τ_c``."""

    steps: int
    max_retries: int
    tau_c: float


@dataclass
class UserProfile:
    """The user's stated targets: ``g_des``, ``τ_w``, calibrated impacts ``K(q)``, and scripted
    changes of ``g_des`` (``{step: g_des}``, effective from that step's first decision).

    Once the user has chosen a ``g_des`` themselves (:meth:`Session.request_g_des`, e.g. on the
    tablet), later scripted changes are skipped (and logged as ``g_des_schedule_skipped``)
    unless ``schedule_overrides_user``."""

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
    """

    def __init__(
        self,
        domain: Domain,
        policy: Policy,
        responder: Responder,
        task: TaskSettings,
        user: UserProfile,
        engagement: EngagementParams,
        workload: WorkloadModel,
        observers: Sequence[Observer] = (),
        seed: int = 0,
        engagement_estimator: Callable[[EngagementParams], Any] = OpenLoopEngagement,
        estimator: Callable[[EstimatorContext], Any] | None = None,
        user_profile: dict[str, Any] | None = None,
        driver: Driver | None = None,
    ):
        self.domain = domain
        self.policy = policy
        self.responder = responder
        self.task = task
        self.user = user
        self.engagement_params = engagement
        self.workload_model = workload
        self.observers = list(observers)
        self.seed = seed
        self.queries = domain.queries.with_impacts(user.impacts)
        self._estimator_factory = engagement_estimator
        self._estimator = estimator
        self.user_profile = user_profile
        self._g_des_request: float | None = None
        self._world = KeyedStream("world")
        self._plan_stream = KeyedStream("plan")
        self._policy_stream = KeyedStream("policy")
        self.driver: Driver = driver if driver is not None else SimulatedDriver()
        self.live: bool | None = None
        self.control = RunControl()
        self.control.add_listener(self._tell_driver)  # the arm first: it stops before anyone else hears
        self.control.add_listener(self._tell_domain)
        # whether the run holds while nobody can press Stop (empc_core.safety); None: when the
        # responder is the participant's tablet. Whoever serves the stop device watches it.
        self.require_stop_device: bool | None = None
        self.domain_label = f"domain {getattr(domain, 'name', type(domain).__name__)!r}"

    def _tell_driver(self, kind: str, source: str) -> None:
        (self.driver.on_stop if kind == "stop" else self.driver.on_continue)(source)

    def _tell_domain(self, kind: str, source: str) -> None:
        hook = getattr(self.domain, "on_stop" if kind == "stop" else "on_continue", None)
        if hook is not None:
            hook(source)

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
        run's start and of its end, however it ends."""
        if self.require_stop_device and not self.control.guarded:
            from .errors import ConfigError

            raise ConfigError(f"{self.domain_label}: safety.require_stop_device is true, and no stop device watches "
                              "this run: serve the participant's tablet (responder: tablet, or --ui)")
        live = self.live if self.live is not None else any(
            getattr(x, "live", False) for x in (self.responder, *self.observers))
        self.driver.begin_run(DriverRun(self.control, bool(live)))
        try:
            use_driver = getattr(self.domain, "use_driver", None)
            if use_driver is not None:
                use_driver(self.driver)
            return self._run(seed, resume)
        finally:
            self.driver.end_run()

    def _run(self, seed: int | None, resume: "ResumePoint | None") -> SessionResult:
        if resume is not None:
            if seed is not None and seed != resume.seed:
                raise ValueError(f"resume: the log's run has seed {resume.seed}, not {seed}")
            seed = resume.seed
        if seed is not None:
            self.seed = seed
        policy_rng = self._policy_stream.stream(self.seed)
        self.policy.reset(self.seed)
        reset = getattr(self.responder, "reset", None)
        if reset is not None:
            reset(self._world.seed_for(self.seed, -1) >> 64)
        who = self.domain_label
        plan = contract.check_plan(self.domain.task_plan(self._plan_stream.stream(self.seed)), who)
        skills = [s.skill for s in plan]
        predicted = [contract.check_prediction(self.domain.confidence_model.predict(s), who, s.index) for s in plan]
        needs_truth = bool(getattr(self.responder, "needs_truth", False))
        make_truth = getattr(self.responder, "true_engagement", None)
        truth = make_truth(self.engagement_params, self.queries) if make_truth is not None else None
        if self._estimator is not None:
            engagement = self._estimator(EstimatorContext(self.engagement_params, self.queries, truth,
                                                          self.user_profile, self.seed))
        else:
            engagement = self._estimator_factory(self.engagement_params)
        observe_answer = getattr(engagement, "observe_answer", None)
        observe_report = getattr(engagement, "observe_report", None)
        planning = getattr(engagement, "planning", None)
        estimate = getattr(engagement, "estimate", None)
        self_report = getattr(self.responder, "self_report", None)
        planned_queries: dict[tuple, Any] = {}
        retry_counts: dict[str, tuple[int, int, int, int]] = {}
        workload = WorkloadTracker(self.workload_model)
        step_decay = self.engagement_params.step_decay
        g_des, tau_w = self.user.g_des, self.user.tau_w
        user_chose = False
        control = self.control
        query_id = 0
        emit = bool(self.observers)
        # the loop's invariants, looked up once per run
        prepare_attempt, execute = self.domain.prepare_attempt, self.domain.execute
        confidence_of = self.domain.confidence_model.confidence
        decide, world_stream, checkpoint = self.policy.decide, self._world.stream, control.checkpoint
        check_attempt, check_confidence, check_result = contract.check_attempt, contract.check_confidence, \
            contract.check_result
        driver = self.driver
        keep_world = emit or driver.interruptible  # a stopped attempt is done again with the same draws
        tries, tau_c, tau_r = self.task.max_retries + 1, self.task.tau_c, self.task.max_retries
        n_steps = len(plan)
        # a target the policy says it does not read reaches it as a value that refuses every use
        reads = targets_read(self.policy)
        unread_g = None if "g_des" in reads else UnreadTarget("g_des", self.policy.name, reads)
        unread_w = None if "tau_w" in reads else UnreadTarget("tau_w", self.policy.name, reads)
        records: list[StepRecord] = []
        estimates: list[Any] = []
        carried: dict[int, list[str]] = {}
        cut_t = None
        if resume is not None:
            records = self._restore(resume, plan, engagement, workload, truth)
            g_des, user_chose, query_id = resume.g_des, resume.user_chose, resume.query_id
            retry_counts.update(self._logged_retry_counts(resume, plan, tau_c))
            if resume.next_step < len(plan):  # (all finished: only the session's end was lost)
                cut_t = plan[resume.next_step].index
                # the cut step's answered queries count in its record: the person did answer them
                carried[cut_t] = [n for t, n in resume.answered if t == cut_t]
        if emit:
            robot = getattr(self.domain, "robot", None)
            home = getattr(self.domain, "robot_home", None)
            self._emit({"event": "session_start", "seed": self.seed, "domain": self.domain.name,
                        "policy": self.policy.name, "T": len(plan), "g_des": g_des, "tau_w": tau_w,
                        "skills": skills, "targets": [s.target for s in plan],
                        "queries": [q.name for q in self.queries],
                        "engagement_only": [q.name for q in self.queries if q.engagement_only],
                        **({"robot": str(robot)} if robot else {}),
                        **({"robot_home": [float(x) for x in home]} if robot and home is not None else {}),
                        **({"resumed_at_step": resume.next_step} if resume is not None else {})})
        for step in plan[len(records):]:
            t = step.index
            asked: list[str] = carried.pop(t, [])
            success = False
            attempts = 0
            low_first = forced_step = False
            first_r, replay = 0, None
            if t == cut_t:  # the step the cut interrupted: its attempts done are not run again
                first_r, replay = len(resume.cut_attempts), resume.cut_answer
                success = bool(resume.cut_attempts) and bool(resume.cut_attempts[-1]["success"])
                attempts = first_r
                done = [d for d in resume.decisions if d[0] == t and d[1] < first_r]
                low_first = any(d[1] == 0 and d[2] <= tau_c for d in done)
                forced_step = any(d[3] and d[4] is not None for d in done)
            for r in range(first_r, first_r if success else tries):
                replayed = replay if replay is not None and replay.attempt == r else None
                checkpoint("decision", t, r, self._emit if emit else None)
                # (a replayed decision had its g_des already; nothing to change without a
                # request or a scripted change at the step's first attempt)
                if replayed is None and (self._g_des_request is not None or (r == 0 and t in self.user.g_des_schedule)):
                    g_des, user_chose = self._next_g_des(g_des, t, r, user_chose, emit)
                # Common random numbers: the world draws the same per (seed, step, attempt)
                # whatever the policy does, so methods are compared on equal footing.
                world = world_stream(self.seed, t, r)
                attempt = check_attempt(prepare_attempt(step, r, world), who)
                confidence = check_confidence(confidence_of(attempt, world), who)
                queries, eng_state, decay = self.queries, engagement.state, step_decay
                if planning is not None:  # the estimator's model: E-MPC plans with its mean
                    model = planning()
                    eng_state, decay = model.state, model.step_decay
                    if model.impacts is not None:
                        key = tuple(sorted(model.impacts.items()))
                        queries = planned_queries.get(key)
                        if queries is None:
                            queries = planned_queries[key] = self.queries.with_impacts(model.impacts)
                state = DecisionState(
                    t=t, T=n_steps, attempt=r, skills=skills, confidence=confidence,
                    predicted_confidence=predicted[t:],
                    queries=queries, engagement=eng_state, step_decay=decay,
                    workload=self.workload_model, history=workload.history(),
                    g_des=g_des if unread_g is None else unread_g,
                    tau_w=tau_w if unread_w is None else unread_w, tau_c=tau_c, tau_r=tau_r, rng=policy_rng, explain=emit,
                    retry_counts=retry_counts,
                )
                if replayed is not None:  # answered before the cut: taken from the log, never asked again
                    query = self.queries.get(replayed.query)
                    decision = Decision(query, forced=replayed.forced)
                    low_first = low_first or (r == 0 and confidence <= tau_c)
                    forced_step = forced_step or replayed.forced
                    answer = None
                    if query.is_task_assistive(step.skill):
                        answer = Answer(query.name, replayed.value, replayed.source,
                                        response_time_s=replayed.response_time_s, correct=replayed.correct)
                else:
                    decision = decide(state)
                    low_first = low_first or (r == 0 and confidence <= tau_c)
                    forced_step = forced_step or (decision.forced and decision.query is not None)
                    if emit:
                        self._emit({"event": "decision", "t": t, "attempt": r, "skill": step.skill,
                                    "confidence": confidence, "query": decision.query.name if decision.query else None,
                                    "forced": decision.forced, "g_des": g_des, "tau_w": tau_w,
                                    "engagement_before": state.g_now, "workload_before": state.workload_now,
                                    **({"explanation": decision.explanation} if decision.explanation else {})})
                    answer = None
                    if decision.query is not None:
                        query = decision.query
                        query_id += 1
                        request = contract.check_request(self.domain.query_request(query, attempt), query, who)
                        if needs_truth:
                            contract.check_truth(request, who)
                        if emit:
                            self._emit({"event": "query", "t": t, "attempt": r, "query": query.name,
                                        "query_id": query_id, "prompt": request.prompt,
                                        "answer_kind": query.answer_kind, "options": request.options,
                                        "task_assistive": query.is_task_assistive(step.skill),
                                        **({"image_size": [int(request.image.shape[1]), int(request.image.shape[0])]}
                                           if getattr(request.image, "shape", None) is not None
                                           and len(request.image.shape) >= 2 else {}),
                                        **({"subject": request.subject} if request.subject else {})})
                        reply = self.responder.ask(request)
                        details = getattr(reply, "details", None) or {}
                        missed = reply.reason if isinstance(reply, NoAnswer) else None
                        if missed is not None:
                            reply = None
                        if emit:
                            self._emit({"event": "answer", "t": t, "attempt": r, "query": query.name,
                                        "query_id": query_id, "answered": reply is not None,
                                        **({"reason": missed} if missed else {}),
                                        **({"source": reply.source, "value": reply.value,
                                            "response_time_s": reply.response_time_s, "correct": reply.correct}
                                           if reply is not None else {}),
                                        **({"details": details} if details else {})})
                        if truth is not None and reply is not None:
                            truth.observe(t, query.name)
                        if observe_answer is not None:
                            observe_answer(AnswerSignal(
                                t=t, query=self.queries.get(query.name), answered=reply is not None,
                                response_time_s=reply.response_time_s if reply is not None else None,
                                correct=reply.correct if reply is not None else None,
                                n_options=len(request.options) if request.options else None,
                                could_lapse=not decision.forced and not query.is_task_assistive(step.skill)))
                        if reply is not None:
                            asked.append(query.name)
                            workload.add((query.q_d, query.q_rd))
                            if observe_answer is None:
                                engagement.observe(t, query.impact)
                            if query.is_task_assistive(step.skill):
                                answer = reply
                checkpoint("motion", t, r, self._emit if emit else None)
                if t == cut_t and r == first_r and resume.cut_stopped is not None:
                    # the log's run was cut while this attempt's motion was stopped: the arm goes
                    # to the domain's safe state before the attempt is done again
                    self._to_safe_state(attempt, step, t, r, MotionOutcome.from_event(resume.cut_stopped), emit)
                if emit:
                    self._emit({"event": "motion", "t": t, "attempt": r, "skill": step.skill, "target": step.target,
                                "assisted": answer is not None})
                world_state = world.bit_generator.state if keep_world else None
                stops = driver.stops
                result = check_result(execute(attempt, answer, world), who)
                if result.stopped or driver.stops != stops:
                    result = self._again_after_stop(result, attempt, answer, world, world_state, step, t, r, emit)
                attempts = r + 1
                if emit:
                    self._emit({"event": "attempt", "t": t, "attempt": r, "skill": step.skill,
                                "target": step.target, "success": result.success, "assisted": result.used_answer,
                                "reason": result.reason, **({"info": result.info} if result.info else {})})
                if result.success:
                    success = True
                    break
            n, k, n_low, k_low = retry_counts.get(step.skill, (0, 0, 0, 0))
            retry_counts[step.skill] = (n + 1, k + forced_step, n_low + low_first, k_low + (forced_step and low_first))
            report = self_report(t) if self_report is not None else None
            if report is not None:
                if emit:
                    self._emit({"event": "self_report", "t": t, "value": report})
                if observe_report is not None:
                    observe_report(t, report)
            est = estimate(t) if estimate is not None else None
            record = StepRecord(
                t=t, skill=step.skill, target=step.target, attempts=attempts, success=success,
                queries=tuple(asked),
                engagement=float(truth.value(t) if truth is not None else engagement.value(t)),
                workload=min(1.0, max(0.0, workload.current())), g_des=g_des, tau_w=tau_w,
            )
            records.append(record)
            if est is not None:
                estimates.append(est)
            if emit:
                self._emit({"event": "step_end", **record.__dict__, "queries": list(record.queries),
                            **({} if est is None else {"estimate": est.mean, "estimate_sd": est.sd,
                                                       "estimate_lo": est.lo, "estimate_hi": est.hi})})
            workload.advance()
        profile = getattr(engagement, "profile", None)
        result = SessionResult(records, compute_metrics(
            engagement=np.array([s.engagement for s in records]),
            workload=np.array([s.workload for s in records]),
            g_des=np.array([s.g_des for s in records]),
            tau_w=np.array([s.tau_w for s in records]),
            success=np.array([s.success for s in records]),
        ), profile() if profile is not None else None, estimates)
        if emit:
            control.checkpoint("end", len(plan), 0, self._emit, hold=False)
            self._emit({"event": "session_end", "metrics": result.metrics.as_dict()})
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
                self._emit({"event": "motion_stopped", "t": t, "attempt": r, "skill": step.skill,
                            "target": step.target, "source": control.stopped_by, "reason": outcome.reason,
                            **outcome.as_event()})
            control.checkpoint("motion", t, r, self._emit if emit else None)  # held until Continue
            again = self._to_safe_state(attempt, step, t, r, outcome, emit)
            if again is not None:  # stopped on the way to the safe state: hold again, from where it is now
                result = AttemptResult.stopped_motion(again)
                continue
            if world_state is not None:
                world.bit_generator.state = world_state
            if emit:
                self._emit({"event": "motion", "t": t, "attempt": r, "skill": step.skill, "target": step.target,
                            "assisted": answer is not None, "again": True})
            stops = driver.stops
            result = contract.check_result(self.domain.execute(attempt, answer, world), who)
            if not (result.stopped or driver.stops != stops):
                return result

    def _to_safe_state(self, attempt: Attempt, step: TaskStep, t: int, r: int, stopped: MotionOutcome,
                       emit: bool) -> MotionOutcome | None:
        """Move to the domain's safe state (``Domain.safe_motion``) from where ``stopped`` left
        the arm; the outcome when that motion was stopped in turn, else None. A safe motion the
        arm could not make holds the run until Continue."""
        safe = getattr(self.domain, "safe_motion", None)
        if safe is None:
            return None
        here = self.driver.live_positions(stopped.joint_names) if stopped.joint_names else None
        if here is not None:  # where the arm is now (it may have moved since it stopped: a drop, a hand)
            stopped = dataclasses.replace(stopped, positions=here)
        motion = safe(attempt, stopped)
        if motion is None:
            return None
        if emit:
            self._emit({"event": "safe_motion", "t": t, "attempt": r, "skill": step.skill, "target": step.target,
                        "duration_s": round(motion.duration, 3)})
        back = self.driver.run(motion)
        if back.stopped:
            return back
        if back.failed:
            self.control.stop("robot", f"the arm did not reach the safe state ({back.reason}); bring it to its "
                                       "home pose, then press Continue")
            self.control.checkpoint("motion", t, r, self._emit if emit else None)
        return None

    def _restore(self, resume: "ResumePoint", plan: list, engagement: Any, workload: WorkloadTracker,
                 truth: Any = None) -> list[StepRecord]:
        """Replay a cut-short run's answered queries into ``engagement`` (as answers without
        signals: an estimator's process model only), the true engagement and ``workload`` (in
        the log's order, each step advancing the workload window) and return its finished steps."""
        observe_answer = getattr(engagement, "observe_answer", None)
        by_name = {q.name: q for q in self.queries}
        records = []
        answered = list(resume.answered)
        for i in range(min(resume.next_step + 1, len(plan))):
            t = plan[i].index
            for _, name in [a for a in answered if a[0] == t]:
                if name not in by_name:
                    raise ValueError(f"resume: the log answers query {name!r}, which this domain does not have")
                workload.add(by_name[name].vector)
                if truth is not None:
                    truth.observe(t, name)
                if observe_answer is not None:
                    observe_answer(AnswerSignal(t=t, query=by_name[name], answered=True))
                else:
                    engagement.observe(t, by_name[name].impact)
            if i < resume.next_step:
                e = resume.steps[i]
                if (int(e["t"]), e["skill"], e["target"]) != (t, plan[i].skill, plan[i].target):
                    raise ValueError(f"resume: finished step {e['t']} of the log is {e['skill']} {e['target']!r}, the "
                                     f"plan's step {t} is {plan[i].skill} {plan[i].target!r}: not the same run")
                records.append(StepRecord(t=t, skill=e["skill"], target=e["target"], attempts=int(e["attempts"]),
                                          success=bool(e["success"]), queries=tuple(e["queries"]),
                                          engagement=float(e["engagement"]), workload=float(e["workload"]),
                                          g_des=float(e["g_des"]), tau_w=float(e["tau_w"])))
                workload.advance()
        return records

    @staticmethod
    def _logged_retry_counts(resume: "ResumePoint", plan: list, tau_c: float) -> dict[str, tuple[int, int, int, int]]:
        """The per-skill retry counts ``(steps, forced steps, steps whose first attempt was at
        or under τ_c, both)`` of a cut-short run's finished steps, from its logged decisions."""
        counts: dict[str, tuple[int, int, int, int]] = {}
        for i in range(min(resume.next_step, len(plan))):
            t, skill = plan[i].index, plan[i].skill
            logged = [d for d in resume.decisions if d[0] == t]
            low = any(d[1] == 0 and d[2] <= tau_c for d in logged)
            forced = any(d[3] and d[4] is not None for d in logged)
            n, k, n_low, k_low = counts.get(skill, (0, 0, 0, 0))
            counts[skill] = (n + 1, k + forced, n_low + low, k_low + (forced and low))
        return counts

    def _next_g_des(self, g_des: float, t: int, r: int, user_chose: bool, emit: bool) -> tuple[float, bool]:
        """``g_des`` for the decision before attempt ``r`` of step ``t``, and whether the user
        has chosen one: the user's latest choice and the step's scripted change, by the rule of
        :class:`UserProfile`."""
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
                    self._emit({"event": "g_des_schedule_skipped", "t": t, "g_des": scheduled,
                                "kept": requested if requested is not None else g_des,
                                "reason": "the user's own choice wins (user.schedule_overrides_user: false)"})
            else:
                g_des = self._set_g_des(scheduled, t, "schedule", emit)
        if requested is not None:
            g_des, user_chose = self._set_g_des(requested, t, "user", emit), True
        return g_des, user_chose

    def _set_g_des(self, value: float, t: int, source: str, emit: bool) -> float:
        if emit:
            self._emit({"event": "g_des_change", "t": t, "g_des": value, "source": source})
        return value
