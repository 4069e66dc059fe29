"""The assembly domain: pick, align, insert, fasten and verify parts on a fixture with the arm.

Before each attempt the ensemble pose estimator looks at the skill's target (drawing from the
attempt's world stream): the part on the table (pick), its hole (align, insert) or the part in
its hole (fasten, verify); the confidence model reads only the estimate's variances. Success
follows from geometry and reach:

The hard query ``mark_alignment`` (a point on the top-down image) is task-assistive for every
skill that acts at a point: pick (the part), align and insert (the hole), fasten (the part in
its hole); the marked point replaces the estimate's. ``confirm_alignment`` (yes/no) assists
verify; ``choose_part`` only engages.

* pick: the grasp point within the kind's ``grasp_tolerance_m`` of the part (keyed parts: yaw
  within ``yaw_tolerance_rad``); the part is then held.
* align / insert: the alignment point (the estimate, or the point the user marked on the
  image, mapped back to the table) within the hole's ``clearance_m``, yaw within tolerance; a
  successful insert releases the part, which settles by ``N(0, settle_sigma_m²)`` per axis and
  may so end up out of place.
* fasten: the part is in place and the driver within ``driver_tolerance_m`` of it; a driver
  that misses pushes the part by its error.
* verify: succeeds when the part really is in place after the attempt. The robot judges from
  its estimate of the part's offset, or takes the user's yes/no; a "no" (or an estimate out of
  tolerance) makes the robot re-seat the part by the estimated offset.

A missing precondition (the part is not held, not inserted) and an unreachable target are
failed attempts with the reason, never errors.

Every planned motion is carried out by the run's driver (``Domain.move``) before the cell
changes; a motion the driver stops leaves the parts as they were, and after Continue the tool
rises ``approach_height_m`` and the arm goes home before the attempt is done again
(:meth:`AssemblyDomain.safe_motion`).
"""

from __future__ import annotations

from dataclasses import dataclass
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
    content,
)
from empc_core.robots import from_where_the_arm_is, retreat_from_stop

from .execution import HOME, ROBOT, MotionPlan, arm_planner
from .motions import align_motion, fasten_motion, insert_motion, pick_motion, verify_motion
from .options import AssemblyOptions
from .perception import PoseEstimate, PoseEstimator, VarianceConfidence, wrap_angle
from .plan import assembly_plan
from .render import View, render_view
from .scene import Part, Scene
from .state import AssemblyState, PartState

__all__ = ["AssemblyObservation", "AssemblyDomain"]

#: Views of the cell (read-only) shared by every domain of the process with the same options, by
#: the options, the view's centre, the parts in view and the estimate's outline, exactly: every
#: method of a comparison meets the same seeds, so often the same cell at the same step. Emptied
#: when it reaches this size (a view of the default 160 px is 77 kB).
_VIEWS_SIZE = 1024
_VIEWS: dict[tuple, View] = {}


def _bytes(a) -> tuple:
    a = np.asarray(a, dtype=float)
    return a.shape, a.tobytes()


class _MotionEnded(Exception):
    """The driver did not finish the attempt's motion (``outcome``: stopped or failed)."""

    def __init__(self, outcome: MotionOutcome):
        super().__init__(outcome.reason)
        self.outcome = outcome


@dataclass(frozen=True, eq=False)
class AssemblyObservation:
    """What the robot perceives before an attempt (``Attempt.observation``).

    Attributes:
        skill: the step's skill; ``part`` the part's name.
        estimate: the ensemble estimate of the skill's target (see the module docstring).
    """

    skill: str
    part: str
    estimate: PoseEstimate


class AssemblyDomain(Domain):
    """Assembly with the ``kinova_gen3`` arm; ``robot``, ``robot_home`` and ``scene_objects``
    let a monitor draw the cell, ``info["trajectory"]`` animates each attempt."""

    name = "assembly"
    robot = ROBOT
    robot_home = list(HOME)

    def __init__(self, options: AssemblyOptions, context: DomainContext):
        self.options = options
        self.steps = context.steps
        self.skills = SkillLibrary(Skill(n, d) for n, d in options.skills.items())
        self.queries = QuerySet((q.interaction(n)
                                 for n, q in options.queries.items()), self.skills)
        self.scene = Scene(options)
        self.scene_objects = self.scene.scene_objects()
        self.estimator = PoseEstimator(options.perception)
        self.confidence_model = VarianceConfidence(options.perception)
        self.planner = arm_planner(options.execution)
        self.state = AssemblyState()

    # --- the run ------------------------------------------------------------------------
    def task_plan(self, rng: np.random.Generator) -> TaskPlan:
        """A new run: the parts back on the table, the plan drawn (see :mod:`empc_assembly.plan`)."""
        self.state.reset()
        return assembly_plan(self.scene.parts, self.steps, self.skills, rng)

    def _target(self, skill: str, part: Part, ps: PartState) -> tuple[np.ndarray, float]:
        """The true pose the estimator looks at for ``skill``: (2,) [m], yaw [rad]."""
        if skill == "pick":
            return part.xy, part.yaw
        pose = ps.pose(part)
        if skill in ("fasten", "verify") and pose is not None:
            return pose[:2], float(pose[2])
        return part.hole_xy, part.hole_yaw

    def prepare_attempt(self, step, index: int, rng: np.random.Generator) -> Attempt:
        part = self.scene.part(step.info["part"])
        xy, yaw = self._target(step.skill, part, self.state.get(step.info["key"]))
        estimate = self.estimator.estimate(xy, yaw, part.kind, step.skill, rng)
        return Attempt(step, index, observation=AssemblyObservation(step.skill, part.name, estimate))

    # --- queries ------------------------------------------------------------------------
    def _view(self, attempt: Attempt, with_image: bool = True) -> View:
        """The image for ``attempt``: centred on the estimate (where the robot's camera aims)."""
        obs: AssemblyObservation = attempt.observation
        o = self.options.render
        if not with_image:
            return View(obs.estimate.xy.copy(), o.px_per_m, np.zeros((o.image_px, o.image_px, 3), dtype=np.uint8))
        poses = self.state.visible_poses(attempt.step.info["round"], list(self.scene.parts))
        outline = None if attempt.step.skill == "verify" else (obs.part, obs.estimate.xy, obs.estimate.yaw)
        centre = np.array(obs.estimate.xy, dtype=float)
        key = (self.__dict__.setdefault("_drawn_from", self.options.model_dump_json()), _bytes(centre),
               tuple((name, _bytes(pose)) for name, pose in poses.items()),
               None if outline is None else (outline[0], _bytes(outline[1]), repr(outline[2])))
        view = _VIEWS.get(key)
        if view is None:
            if len(_VIEWS) >= _VIEWS_SIZE:
                _VIEWS.clear()
            centre.setflags(write=False)
            view = _VIEWS[key] = render_view(self.scene, centre, o, parts=poses, outline=outline)
        return view

    def point_truth(self, attempt: Attempt) -> np.ndarray:
        """The true point (2,) [m] a marking answer should give: the part on the table (pick),
        the hole (align, insert), the part where it sits (fasten)."""
        step = attempt.step
        part = self.scene.part(step.info["part"])
        return self._target(step.skill, part, self.state.get(step.info["key"]))[0]

    def _prompt(self, query: InteractionType, attempt: Attempt) -> str:
        """The query's prompt for the step's skill, naming the part."""
        prompt = self.options.prompts.get(query.name, query.name)
        if isinstance(prompt, dict):
            prompt = prompt.get(attempt.step.skill, next(iter(prompt.values())))
        return f"{prompt} ({self.scene.part(attempt.step.info['part']).name})"

    @content("mark_alignment")
    def _mark_alignment(self, query: InteractionType, attempt: Attempt) -> QueryRequest:
        view = self._view(attempt)
        truth = {"points": view.to_px(self.point_truth(attempt)).tolist()}
        return QueryRequest(query, attempt.step, attempt.index, self._prompt(query, attempt), image=view.image,
                            fields={"points": 1}, truth=truth)

    @content("confirm_alignment")
    def _confirm_alignment(self, query: InteractionType, attempt: Attempt) -> QueryRequest:
        step = attempt.step
        truth = self.state.get(step.info["key"]).in_place(self.scene.part(step.info["part"]))
        return QueryRequest(query, step, attempt.index, self._prompt(query, attempt), image=self._view(attempt).image,
                            truth=bool(truth))

    @content("choose_part")
    def _choose_part(self, query: InteractionType, attempt: Attempt) -> QueryRequest:
        names = self.scene.part_names
        return QueryRequest(query, attempt.step, attempt.index, self._prompt(query, attempt), options=names,
                            image=self._view(attempt).image, fields={"options": names},
                            truth=self.scene.part(attempt.step.info["part"]).name)

    # --- execution ----------------------------------------------------------------------
    def execute(self, attempt: Attempt, answer: Answer | None, rng: np.random.Generator) -> AttemptResult:
        """Plan and judge the attempt. ``info`` (JSON-serialisable): ``part``, ``skill``,
        ``source`` (``"estimate"``, ``"marked"`` or ``"user"``), the estimate's mean and
        variances, ``error_m`` / ``yaw_error_rad`` of the point used against the truth (where
        defined), ``reach_ok``, ``trajectory_s``, ``trajectory`` and ``answer_note`` when an
        answer was not usable."""
        settle = rng.normal(0.0, self.options.execution.settle_sigma_m, 2)  # drawn on every path
        step = attempt.step
        part = self.scene.part(step.info["part"])
        ps = self.state.get(step.info["key"])
        obs: AssemblyObservation = attempt.observation
        info: dict[str, Any] = {"part": part.name, "skill": step.skill, "source": "estimate", **obs.estimate.summary()}
        handler = getattr(self, f"_{step.skill}")
        try:
            success, reason, motion, used = handler(attempt, part, ps, answer, settle, info)
        except _MotionEnded as ended:  # the cell is as it was: no handler changes it before its motion
            if ended.outcome.stopped:
                return AttemptResult.stopped_motion(ended.outcome)
            return AttemptResult(False, reason=f"{part.name}: the arm's {step.skill} failed ({ended.outcome.reason})",
                                 info={"part": part.name, "skill": step.skill, "motion_failed": ended.outcome.reason})
        info["reach_ok"] = motion.ok if motion is not None else None
        info["trajectory_s"] = motion.duration if motion is not None else 0.0
        info["trajectory"] = motion.display() if motion is not None else {"times": [], "positions": []}
        info["in_place"] = ps.in_place(part)
        return AttemptResult(bool(success), used_answer=used, reason=f"{part.name}: {reason}", info=info)

    def _plan(self, motion_fn, part: Part, xy, yaw: float, what: str, **kw) -> MotionPlan:
        """Plan the motion and, when it was planned, carry it out through the driver."""
        approach, waypoints = motion_fn(self.scene, self.options.execution, part, xy, yaw, **kw)
        plan = self.planner.plan(approach, waypoints, what)
        if plan.ok:
            chain, o = self.planner.chain, self.options.execution
            here = self.driver.positions(chain.joint_names) if self.driver is not None else None
            segments = from_where_the_arm_is(chain, here, plan.segments, cart_speed_cap=o.cart_speed_cap_m_s,
                                             frame=o.tool_frame, dt=o.dt_s)  # from home: back there first
            outcome = self.move(Motion(motion_fn.__name__.removesuffix("_motion"), chain.joint_names, segments,
                                       {"part": part.name, "xy_m": [float(v) for v in xy], "yaw_rad": float(yaw),
                                        "what": what}, part.name))
            if not outcome.done:
                raise _MotionEnded(outcome)
        return plan

    def safe_motion(self, attempt: Attempt, stopped: MotionOutcome) -> Motion | None:
        """From where a stopped motion left the arm: the tool straight up ``approach_height_m``,
        then home. None when the arm is home already or where it is is unknown."""
        chain, o = self.planner.chain, self.options.execution
        plan = retreat_from_stop(chain, stopped.positions, self.planner.home, (0.0, 0.0, o.approach_height_m),
                                 frame=o.tool_frame, cart_speed_cap=o.cart_speed_cap_m_s, dt=o.dt_s,
                                 max_step=o.max_step_m, max_rot_step=o.max_rot_step_rad)
        if plan is None:
            return None
        return Motion.from_plan(plan, "safe", chain.joint_names, {"part": attempt.step.info["part"]},
                                attempt.step.target)

    def _errors(self, part: Part, xy, yaw: float, true_xy, true_yaw: float, info: dict) -> tuple[float, float, bool]:
        """Lateral error [m], yaw error [rad] and whether the yaw is within tolerance."""
        error = float(np.hypot(*(np.asarray(xy) - true_xy)))
        yaw_error = float(wrap_angle(yaw - true_yaw))
        yaw_ok = not part.kind.keyed or abs(yaw_error) <= part.kind.yaw_tolerance_rad
        info.update(error_m=error, yaw_error_rad=yaw_error)
        return error, yaw_error, yaw_ok

    def _marked_point(self, attempt: Attempt, answer: Answer | None, info: dict) -> np.ndarray | None:
        """The point the user marked, mapped back to base_link (2,) [m], or ``None``."""
        if answer is None:
            return None
        value = answer.value if isinstance(answer.value, dict) else {}
        try:
            pixels = np.asarray(value.get("points", []), dtype=float).reshape(-1, 2)
        except (TypeError, ValueError):
            info["answer_note"] = "answer ignored: points are not (u, v) pairs"
            return None
        if len(pixels) < 1 or not np.all(np.isfinite(pixels[0])):
            info["answer_note"] = "answer ignored: no finite point"
            return None
        info["source"] = "marked"
        info["marked_px"] = pixels[0].tolist()
        return self._view(attempt, with_image=False).from_px(pixels[:1])[0]

    def _pick(self, attempt, part, ps, answer, settle, info):
        xy, yaw, used = self._aligned_point(attempt, part, answer, info)
        motion = self._plan(pick_motion, part, xy, yaw, "pick")
        if not motion.ok:
            return False, motion.reason, motion, used
        error, _, yaw_ok = self._errors(part, xy, yaw, part.xy, part.yaw, info)
        ps.held = error <= part.kind.grasp_tolerance_m and yaw_ok
        if ps.held:
            return True, f"grasped at the {info['source']} point ({error * 1e3:.1f} mm off) in {motion.duration:.1f} s", motion, used
        what = "grasp yaw off" if not yaw_ok and error <= part.kind.grasp_tolerance_m else "grasp point off"
        return False, f"{what} ({error * 1e3:.1f} mm, tolerance {part.kind.grasp_tolerance_m * 1e3:.1f} mm)", motion, used

    def _aligned_point(self, attempt, part, answer, info):
        est = attempt.observation.estimate
        marked = self._marked_point(attempt, answer, info)
        return (est.xy if marked is None else marked), est.yaw, marked is not None

    def _align(self, attempt, part, ps, answer, settle, info):
        if not ps.held:
            return False, "not holding the part (the pick failed)", None, False
        xy, yaw, used = self._aligned_point(attempt, part, answer, info)
        motion = self._plan(align_motion, part, xy, yaw, "align")
        if not motion.ok:
            return False, motion.reason, motion, used
        error, _, yaw_ok = self._errors(part, xy, yaw, part.hole_xy, part.hole_yaw, info)
        return self._fit_verdict("aligned", info["source"], part, error, yaw_ok, motion, used)

    def _fit_verdict(self, verb, source, part, error, yaw_ok, motion, used):
        c = part.kind.clearance_m
        if error > c:
            return False, f"{source} point {error * 1e3:.1f} mm off the hole (clearance {c * 1e3:.1f} mm)", motion, used
        if not yaw_ok:
            return False, f"{source} point in clearance, yaw off tolerance", motion, used
        return True, f"{verb} at the {source} point ({error * 1e3:.1f} mm off) in {motion.duration:.1f} s", motion, used

    def _insert(self, attempt, part, ps, answer, settle, info):
        if not ps.held:
            return False, "not holding the part (the pick failed)", None, False
        xy, yaw, used = self._aligned_point(attempt, part, answer, info)
        motion = self._plan(insert_motion, part, xy, yaw, "insert")
        if not motion.ok:
            return False, motion.reason, motion, used
        error, yaw_error, yaw_ok = self._errors(part, xy, yaw, part.hole_xy, part.hole_yaw, info)
        ok, reason, motion, used = self._fit_verdict("inserted", info["source"], part, error, yaw_ok, motion, used)
        if ok:  # released: the part settles where it went in, shifted a little
            ps.held = False
            ps.offset = np.array([xy[0] - part.hole_xy[0] + settle[0], xy[1] - part.hole_xy[1] + settle[1], yaw_error])
        return ok, reason, motion, used

    def _fasten(self, attempt, part, ps, answer, settle, info):
        pose = ps.pose(part)
        if pose is None:
            return False, "not in its hole (the insert failed)", None, False
        xy, yaw, used = self._aligned_point(attempt, part, answer, info)
        motion = self._plan(fasten_motion, part, xy, yaw, "fasten")
        if not motion.ok:
            return False, motion.reason, motion, used
        error, _, _ = self._errors(part, xy, yaw, pose[:2], float(pose[2]), info)
        if not ps.in_place(part):
            return False, "not seated in its hole, cannot fasten", motion, used
        if error > part.kind.driver_tolerance_m:
            ps.offset[:2] += np.asarray(xy) - pose[:2]  # the slipping driver pushes the part
            return False, (f"driver slipped ({error * 1e3:.1f} mm off, tolerance "
                           f"{part.kind.driver_tolerance_m * 1e3:.1f} mm) and pushed the part"), motion, used
        ps.fastened = True
        return True, f"fastened at the {info['source']} point in {motion.duration:.1f} s", motion, used

    def _verify(self, attempt, part, ps, answer, settle, info):
        pose = ps.pose(part)
        if pose is None:
            return False, "nothing to verify: the part was never inserted", None, False
        est = attempt.observation.estimate
        offset_est = np.asarray(est.xy) - part.hole_xy
        yaw_est = float(wrap_angle(est.yaw - part.hole_yaw))
        if answer is not None and isinstance(answer.value, (bool, np.bool_)):
            judged_ok, judge = bool(answer.value), "user"
            info["source"] = "user"
        else:
            if answer is not None:
                info["answer_note"] = "answer ignored: not yes/no"
            yaw_ok = not part.kind.keyed or abs(yaw_est) <= part.kind.yaw_tolerance_rad
            judged_ok, judge = bool(np.hypot(*offset_est) <= part.kind.clearance_m and yaw_ok), "estimate"
        info.update(estimated_offset_m=offset_est.tolist(), true_offset_m=ps.offset[:2].tolist(), judged_ok=judged_ok)
        used = judge == "user"
        if judged_ok:
            motion = self._plan(verify_motion, part, est.xy, est.yaw, "verify")
            if not motion.ok:
                return False, motion.reason, motion, used
            if ps.in_place(part):
                return True, f"in place ({judge}: looks aligned)", motion, used
            off = float(np.hypot(*ps.offset[:2]))
            return False, f"{judge} judged it aligned but it is {off * 1e3:.1f} mm off", motion, used
        # Re-seat: grasp at the estimate, move it by the estimated offset.
        motion = self._plan(verify_motion, part, est.xy, est.yaw, "re-seat", correct_to=part.hole_xy)
        if not motion.ok:
            return False, motion.reason, motion, used
        ps.offset = ps.offset - np.array([offset_est[0], offset_est[1], yaw_est])
        if ps.in_place(part):
            return True, f"{judge} judged it off; re-seated in {motion.duration:.1f} s", motion, used
        off = float(np.hypot(*ps.offset[:2]))
        return False, f"{judge} judged it off; re-seated but still {off * 1e3:.1f} mm off", motion, used
