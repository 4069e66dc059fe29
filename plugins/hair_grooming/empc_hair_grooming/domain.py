"""The hair-grooming domain: the Kinova Gen3 combing the sections of a head model.

Task plan: the sections in an order drawn per run; each section takes ``detangle_spray`` (only
when its initial tangle is at least ``tangle.spray_threshold``), then ``comb``, then ``smooth``;
when every section is done a new round starts in a new order, until the run's ``T`` steps are
planned (the plan is cut after step ``T``). The initial tangle levels are drawn with the plan.

Queries: ``draw_stroke`` (hard, assists ``comb``): the user draws the stroke's start and end on
the section's picture; they are mapped back to the head and replace the planner's stroke.
``choose_section`` and ``style_mcq`` (easy) are engagement-only: the plan fixes the order of the
sections and no answer about preference changes whether a skill succeeds, so declaring either
task-assistive would let the controller count on an answer that cannot rescue a step.

Success: ``detangle_spray`` when the nozzle pose is reachable and the nozzle does not clog;
``comb`` when the motion is planned, the stroke is usable (``stroke.py``) and it does not snag
(``tangle.py``); ``smooth`` when planned and it does not snag.

Every planned motion is carried out by the run's driver (``Domain.move``) before the hair
changes; a motion the driver stops leaves the hair as it was, and after Continue the comb backs
away from the head along the surface normal and the arm goes home before the attempt is done
again (:meth:`HairGroomingDomain.safe_motion`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from empc_core.domain import (
    Answer,
    Attempt,
    AttemptResult,
    Domain,
    DomainContext,
    Motion,
    MotionOutcome,
    QueryRequest,
    QuerySet,
    InteractionType,
    Skill,
    SkillLibrary,
    TaskPlan,
    TaskStep,
    content,
)

from empc_core.robots import from_where_the_arm_is, retreat_from_stop

from .execution import HOME, ROBOT, TOOL_FRAME, MotionPlan, grooming_planner
from .options import HairGroomingOptions
from .perception import GroomingConfidence, Perception, TangleDetector
from .render import render_section
from .stroke import StrokeJudgement, ideal_stroke, judge_stroke
from .tangle import TangleState

__all__ = ["HairGroomingDomain"]


class _MotionEnded(Exception):
    """The driver did not finish the attempt's motion (``outcome``: stopped or failed)."""

    def __init__(self, outcome: MotionOutcome):
        super().__init__(outcome.reason)
        self.outcome = outcome


class HairGroomingDomain(Domain):
    """Grooming a spherical head's sections with a comb on the Kinova Gen3.

    ``robot``, ``robot_home`` and ``scene_objects`` tell a monitor what to draw; each attempt's
    ``info["trajectory"]`` carries its planned motion."""

    name = "hair_grooming"
    robot = ROBOT
    robot_home = [float(x) for x in HOME]

    def __init__(self, options: HairGroomingOptions, context: DomainContext):
        self.options = options
        self.steps = context.steps
        self.skills = SkillLibrary(Skill(n, d) for n, d in options.skills.items())
        self.queries = QuerySet((q.interaction(n)
                                 for n, q in options.queries.items()), self.skills)
        self.head = options.build_head()
        self.ideal = {name: ideal_stroke(self.head, s, options.stroke.span) for name, s in self.head.sections.items()}
        self.views = {name: render_section(self.head, s, options.render) for name, s in self.head.sections.items()}
        self.detector = TangleDetector(self.head, options.perception)
        self.confidence_model = GroomingConfidence(options.perception)
        self.planner = grooming_planner(self.head, options.execution)
        self.tangle = TangleState.draw(options.tangle, list(self.head.sections), np.random.default_rng(0))
        self.scene_objects = self._scene_objects()

    def _scene_objects(self) -> list[dict[str, Any]]:
        """The head as a sphere and a small sphere at each section's centre (base frame [m])."""
        head = self.head
        objects: list[dict[str, Any]] = [{"name": "head", "shape": "sphere", "radius": head.radius,
                                          "position": head.centre.tolist(),
                                          "color": list(self.options.render.hair_colour)}]
        for name, s in head.sections.items():
            objects.append({"name": name, "shape": "sphere", "radius": 0.008,
                            "position": head.point(s.theta, s.phi).tolist(),
                            "color": list(self.options.render.highlight_colour)})
        return objects

    def task_plan(self, rng: np.random.Generator) -> TaskPlan:
        names = list(self.head.sections)
        self.tangle = TangleState.draw(self.options.tangle, names, rng)
        initial = dict(self.tangle.level)
        steps: list[TaskStep] = []
        while len(steps) < self.steps:
            for i in rng.permutation(len(names)):
                section = names[i]
                skills = (["detangle_spray"] if initial[section] >= self.options.tangle.spray_threshold else [])
                for skill in skills + ["comb", "smooth"]:
                    t = len(steps) + 1
                    steps.append(TaskStep(t, skill, f"{section}_{t}", {"section": section}))
        return TaskPlan(steps[: self.steps], self.skills)

    def prepare_attempt(self, step: TaskStep, index: int, rng: np.random.Generator) -> Attempt:
        section = step.info["section"]
        level = self.tangle.level[section]
        perception = self.detector.perceive(step.skill, section, level, self.ideal[section], rng)
        return Attempt(step, index, observation=perception, latent={"tangle": level})

    @content("draw_stroke")
    def _draw_stroke(self, query: InteractionType, attempt: Attempt) -> QueryRequest:
        step, section = attempt.step, attempt.step.info["section"]
        return QueryRequest(query, step, attempt.index, self.options.prompts.get(query.name, query.name),
                            image=self.views[section].image, fields={"points": 2},
                            truth={"points": self.views[section].to_px(self.ideal[section]).tolist()})

    @content("choose_section")
    def _choose_section(self, query: InteractionType, attempt: Attempt) -> QueryRequest:
        step, section = attempt.step, attempt.step.info["section"]
        names = list(self.head.sections)
        return QueryRequest(query, step, attempt.index, self.options.prompts.get(query.name, query.name),
                            options=names, image=self.views[section].image, fields={"options": names}, truth=section)

    @content("style_mcq")
    def _style_question(self, query: InteractionType, attempt: Attempt) -> QueryRequest:
        step, section = attempt.step, attempt.step.info["section"]
        styles = list(self.options.styles)
        return QueryRequest(query, step, attempt.index, self.options.prompts.get(query.name, query.name),
                            options=styles, image=self.views[section].image, fields={"options": styles},
                            truth=styles[0])

    def execute(self, attempt: Attempt, answer: Answer | None, rng: np.random.Generator) -> AttemptResult:
        """Plan and judge the attempt; ``reason`` is one line for the step table.

        ``info`` (JSON): ``section``, ``tangle_before``/``tangle_after``, ``tangle_estimate``,
        ``reach_ok``, ``approach_ik_error_m``, ``trajectory_s``, ``trajectory`` (0.1 s samples),
        for ``comb`` also ``source`` (``"planned"`` or ``"drawn"``), ``stroke_m`` (2, 3) [m],
        ``stroke_variance_m2``, ``inside``, ``length_m``, ``direction_error_rad``, ``quality``,
        ``p_snag``, ``snagged``, and ``answer_note`` when a drawn answer was not used."""
        step = attempt.step
        section = step.info["section"]
        u = float(rng.random())  # drawn first on every path: the same world for every policy
        try:
            return self._execute(attempt, answer, u)
        except _MotionEnded as ended:  # the hair is as it was: nothing below changed it
            if ended.outcome.stopped:
                return AttemptResult.stopped_motion(ended.outcome)
            return AttemptResult(False, reason=f"{section}: the arm's {step.skill} failed ({ended.outcome.reason})",
                                 info={"section": section, "motion_failed": ended.outcome.reason})

    def _move(self, motion: MotionPlan, step: TaskStep, **parameters: Any) -> None:
        """Carry a planned motion out through the driver (a failed plan moves nothing)."""
        if not motion.ok:
            return
        chain, o = self.planner.chain, self.options.execution
        here = self.driver.positions(chain.joint_names) if self.driver is not None else None
        segments = from_where_the_arm_is(chain, here, motion.segments, cart_speed_cap=o.cart_speed_cap_m_s,
                                         frame=TOOL_FRAME, dt=o.dt_s)  # from home: back there first
        outcome = self.move(Motion(step.skill, chain.joint_names, segments,
                                   {"section": step.info["section"], **parameters}, step.target))
        if not outcome.done:
            raise _MotionEnded(outcome)

    def safe_motion(self, attempt: Attempt, stopped: MotionOutcome) -> Motion | None:
        """From where a stopped motion left the arm: the comb backs ``approach_clearance_m`` away
        from the head along its own axis (out of the hair), then the arm goes home. None when
        the arm is home already or where it is is unknown."""
        chain, o = self.planner.chain, self.options.execution

        def away(q: np.ndarray) -> np.ndarray:
            return -chain.fk(q, TOOL_FRAME)[:3, 2] * o.approach_clearance_m  # the comb's z axis points into the head

        plan = retreat_from_stop(chain, stopped.positions, self.planner.home, away, frame=TOOL_FRAME,
                                 cart_speed_cap=o.cart_speed_cap_m_s, dt=o.dt_s, max_step=o.max_step_m,
                                 max_rot_step=o.max_rot_step_rad)
        if plan is None:
            return None
        return Motion.from_plan(plan, "safe", chain.joint_names, {"section": attempt.step.info["section"]},
                                attempt.step.target)

    def _execute(self, attempt: Attempt, answer: Answer | None, u: float) -> AttemptResult:
        step = attempt.step
        section = step.info["section"]
        perception: Perception = attempt.observation
        before = self.tangle.level[section]
        info: dict[str, Any] = {"section": section, "tangle_before": before,
                                "tangle_estimate": perception.tangle_estimate}
        if step.skill == "detangle_spray":
            s = self.head.section(section)
            motion = self.planner.spray(self.head.point(s.theta, s.phi), self.head.growth_direction(s))
            self._move(motion, step)
            clogged = u < self.options.tangle.clog_probability
            success = motion.ok and not clogged
            if success:
                self.tangle.spray(section)
            reason = motion.reason or ("the nozzle clogged" if clogged else f"sprayed in {motion.duration:.1f} s")
            used = False
        elif step.skill == "smooth":
            motion = self.planner.stroke(self.ideal[section], self.options.execution.smooth_clearance_m, "smooth")
            self._move(motion, step)
            p = self.tangle.smooth_snag_probability(section)
            snagged = motion.ok and u < p
            success = motion.ok and not snagged
            if success:
                self.tangle.smooth(section)
            info.update(p_snag=p, snagged=snagged)
            reason = motion.reason or ("the pass snagged on tangles" if snagged else f"smoothed in {motion.duration:.1f} s")
            used = False
        else:
            success, motion, reason, used = self._comb(step, perception, answer, u, info)
        info.update(tangle_after=self.tangle.level[section], reach_ok=motion.ok,
                    approach_ik_error_m=float(motion.approach_ik_error_m), trajectory_s=float(motion.duration),
                    trajectory=motion.display())
        return AttemptResult(bool(success), used_answer=used, reason=f"{section}: {reason}", info=info)

    def _comb(self, step: TaskStep, perception: Perception, answer: Answer | None, u: float,
              info: dict[str, Any]) -> tuple[bool, MotionPlan, str, bool]:
        section = step.info["section"]
        stroke, source = perception.stroke, "planned"
        if answer is not None and answer.correct is not False:
            drawn, note = self._drawn_stroke(section, answer)
            if drawn is not None:
                stroke, source = drawn, "drawn"
            else:
                info["answer_note"] = note
        verdict: StrokeJudgement = judge_stroke(self.head, self.head.section(section), stroke, self.options.stroke)
        motion = self.planner.stroke(stroke)
        self._move(motion, step, source=source, stroke_m=np.asarray(stroke).tolist())
        info.update(source=source, stroke_m=np.asarray(stroke).tolist(),
                    stroke_variance_m2=perception.stroke_variance_m2, inside=verdict.inside,
                    length_m=verdict.length_m, direction_error_rad=verdict.direction_error_rad,
                    quality=verdict.quality)
        used = source == "drawn"
        if not motion.ok:
            return False, motion, motion.reason, used
        if not verdict.usable:
            why = ("a stroke end is outside the section" if not verdict.inside else
                   f"the stroke is {verdict.length_m * 1e3:.0f} mm long" if verdict.length_m < self.options.stroke.min_length_m
                   else f"the stroke is {verdict.direction_error_rad:.2f} rad off the hair's direction")
            info.update(p_snag=None, snagged=False)
            return False, motion, f"{source} stroke: {why}", used
        p = self.tangle.snag_probability(section, verdict.quality)
        snagged = u < p
        self.tangle.comb(section, verdict.quality, snagged)
        info.update(p_snag=p, snagged=snagged)
        if snagged:
            return False, motion, f"{source} stroke (quality {verdict.quality:.2f}) snagged on tangles", used
        return True, motion, f"{source} stroke (quality {verdict.quality:.2f}) combed in {motion.duration:.1f} s", used

    def _drawn_stroke(self, section: str, answer: Answer) -> tuple[np.ndarray | None, str]:
        """The stroke (2, 3) [m] under the drawn pixels, or ``None`` and why it is unusable."""
        value = answer.value if isinstance(answer.value, dict) else {}
        try:
            pixels = np.asarray(value.get("points", []), dtype=float).reshape(-1, 2)
        except (TypeError, ValueError):
            return None, "answer ignored: points are not (u, v) pairs"
        if len(pixels) < 2:
            return None, f"answer ignored: 2 points needed, got {len(pixels)}"
        points = self.views[section].from_px(pixels[:2])
        if not np.all(np.isfinite(points)):
            return None, "answer ignored: a point is off the head"
        return points, ""
