"""The embodied feeding domain (``model: embodied``): a plate of food, perception, an arm.

A plan visits the plate's items in rounds (every item once per round, in an order drawn per
run). Before each attempt the skill-parameter estimator looks at the item (drawing from the
attempt's world stream) and the confidence model reads its output. A task-assistive answer's
drawn points, given on the item's crop, are mapped back to the plate and replace the estimate;
then the arm's motion is planned and carried out by the run's driver (``Domain.move``: the
simulated arm, or a real one), and the attempt succeeds when the arm can reach the action and
the action acquires the item by its geometry (and the bite does not slip off). An attempt's
motion starts at the home pose (``execution.home_rad``, by default the Gen3 model's ``HOME``);
when the last motion left the arm elsewhere (lifted above the last bite) a joint move back home
comes first, and with ``execution.end_at_home`` every motion ends back home, so that a wrist
camera looks at the plate from there before the next attempt. A motion the
driver stops makes the attempt stopped; after Continue the arm lifts the utensil out of the food
and goes back to its home pose above the plate (:meth:`EmbodiedFeedingDomain.safe_motion`)
before the attempt is done again.
"""

from __future__ import annotations

import json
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
    InteractionType,
    TaskPlan,
    TaskStep,
    content,
)
from empc_core.perception import NoDepth
from empc_core.robots import from_where_the_arm_is, retreat_from_stop
from empc_core.robots.kinova_gen3 import HOME, UTENSIL_FRAME

from .acquisition import Action, Judgement, ideal_action, judge
from .candidates import ANGLE_PROMPT, LINE_DIRECTIONS, mask_candidates
from .domain import FeedingOptions, feeding_library, feeding_prompt
from .execution import ROBOT, arm_planner
from .interactions import TransparentInteractions
from .perception import EstimatorConfidence, Perception, SkillEstimator
from .plates import FoodItem
from .render import render_crop, render_plate

__all__ = ["EmbodiedFeedingDomain"]

_VERB = {"skewer": "skewered", "scoop": "scooped", "twirl": "twirled"}

#: Crops and plate pictures (read-only) shared by every domain of the process drawn from the same
#: plate, food types, render and geometry options (:func:`_drawing_key`): a comparison builds a
#: domain per condition, all of one plate. Emptied when it reaches this size (a picture is
#: 0.3 MB at most).
_DRAWN_SIZE = 128
_DRAWN: dict[tuple, Any] = {}


def _drawing_key(options: FeedingOptions) -> tuple[str, ...]:
    """Everything a crop or a plate picture is drawn from, exactly (JSON keeps -0.0 and every
    digit of a float)."""
    foods = {name: food.model_dump(mode="json") for name, food in sorted(options.food_types.items())}
    return (options.plate.model_dump_json(), json.dumps(foods), options.render.model_dump_json(),
            options.geometry.model_dump_json())


def _drawn(key: tuple, draw):
    found = _DRAWN.get(key)
    if found is None:
        if len(_DRAWN) >= _DRAWN_SIZE:
            _DRAWN.clear()
        found = _DRAWN[key] = draw()
    return found


def _read_only(image: np.ndarray) -> np.ndarray:
    image.setflags(write=False)
    return image


class EmbodiedFeedingDomain(TransparentInteractions, Domain):
    """Bite acquisition from the options' plate with the Kinova Gen3.

    ``robot`` and ``robot_home`` (the planner's home pose, ``execution.home_rad``) tell a monitor
    which registered arm to draw, the ros2 driver where the arm rests and the fake robot where it
    starts; each attempt's ``info["trajectory"]`` carries its planned motion for the monitor to
    animate."""

    name = "feeding"
    robot = ROBOT
    robot_home = [float(x) for x in HOME]
    # What the participant's tablet says the robot is doing ({target}: the item, in plain words).
    status_words = {
        "thinking": "Looking at the plate",
        "skewer": "Picking up the {target}",
        "scoop": "Scooping the {target}",
        "twirl": "Twirling the {target}",
        "retrying": "That bite did not work. Trying the {target} again",
        "done": "All done. Enjoy your meal!",
    }

    def __init__(self, options: FeedingOptions, context: DomainContext):
        self.options = options
        self.steps = context.steps
        self.skills, self.queries = feeding_library(options)
        self.plate = options.plate
        self._drawn_from = _drawing_key(options)
        self.crops = {item.name: _drawn(("crop", item.name, *self._drawn_from), lambda item=item: render_crop(
            self.plate, item, options.food_types[item.food], options.render, options.geometry))
            for item in self.plate.items}
        self.estimator = SkillEstimator(options.perception)
        self.confidence_model = EstimatorConfidence(options.perception)
        self.planner = arm_planner(options.execution)
        self.robot_home = [float(x) for x in self.planner.home]
        self.scene_objects = self._scene_objects()

    def _scene_objects(self) -> list[dict[str, Any]]:
        """The plate and its items for a monitor's 3D view (base frame [m]): the plate a thin
        cylinder, each item a box (a cylinder when round) of its size, in its food's colour."""
        plate = self.plate
        objects: list[dict[str, Any]] = [{
            "name": "plate", "shape": "cylinder", "radius": plate.radius, "height": 0.01,
            "position": [plate.centre[0], plate.centre[1], plate.centre[2] - 0.005],
            "color": list(self.options.render.plate_colour)}]
        for item in plate.items:
            (x, y, yaw), (length, width) = item.pose, item.size
            centre = plate.to_base([[x, y]])[0] + [0.0, 0.0, 0.01]
            colour = list(self.options.food_types[item.food].colour)
            if item.shape == "round":
                objects.append({"name": item.name, "shape": "cylinder", "radius": length / 2, "height": 0.02,
                                "position": centre.tolist(), "color": colour})
            else:
                objects.append({"name": item.name, "shape": "box", "dimensions": [length, width, 0.02],
                                "yaw": yaw, "position": centre.tolist(), "color": colour})
        return objects

    def camera_scene(self):
        """The plate and its items as a scene a fake camera draws
        (:class:`empc_core.perception.Scene`, base frame): what the fake robot's wrist camera
        looks at (``empc fake-robot --camera``)."""
        from .camera_scene import plate_scene

        o = self.options
        return plate_scene(self.plate, o.food_types, o.render, o.geometry)

    camera_view = None  # the robot's own perception (camera_view.CameraPerception) when the run config has one

    def use_perception(self, setup) -> None:
        """The run config's ``perception:`` (an :class:`empc_core.perception.PerceptionSetup`): from
        now on each attempt looks at the camera's frame, not at the drawn plate
        (:mod:`.camera_view`). A fake camera without a scene is shown this plate from above."""
        from .camera_scene import overhead_pose
        from .camera_view import CameraPerception, CameraViewOptions

        camera = setup.camera
        if getattr(camera, "scene", "n/a") is None and hasattr(camera, "show"):
            camera.show(self.camera_scene(), lambda: overhead_pose(self.plate))
        options = CameraViewOptions(max_frame_age_s=setup.max_frame_age_s, wait_s=setup.wait_s,
                                    depth_search_px=setup.depth_search_px, passes=setup.passes,
                                    crop_px=self.options.render.crop_px)
        self.camera_view = CameraPerception(camera, setup.segmenter, setup.skill_estimator, self.plate, options,
                                            control=lambda: self.driver.control if self.driver is not None else None,
                                            moved_at=self._moved_at)

    def use_driver(self, driver) -> None:
        """The run's driver (kept in :attr:`driver`); with a camera, the camera's run begins too
        (:meth:`empc_core.perception.Camera.begin_run`: the ``ros2`` camera connects to rosbridge
        here, or raises :class:`~empc_core.perception.CameraError` saying why not)."""
        super().use_driver(driver)
        if self.camera_view is not None:
            self.camera_view.camera.begin_run()

    def end_run(self) -> None:
        """The run ended: so does the camera's (the ``ros2`` camera unsubscribes and disconnects;
        the next run connects again)."""
        if self.camera_view is not None:
            self.camera_view.camera.end_run()

    def _moved_at(self) -> float | None:
        """When the arm's last motion ended [s, Unix time], or None."""
        outcome = self.driver.last_outcome if self.driver is not None else None
        return getattr(outcome, "ended_at", None) or None

    def task_plan(self, rng: np.random.Generator) -> TaskPlan:
        items = self.plate.items
        rounds = -(-self.steps // len(items))
        order = np.concatenate([rng.permutation(len(items)) for _ in range(rounds)])[: self.steps]
        steps = [TaskStep(t + 1, items[i].skill, f"{items[i].name}_{t + 1}",
                          {"item": items[i].name, "food": items[i].food, "shape": items[i].shape})
                 for t, i in enumerate(order)]
        return TaskPlan(steps, self.skills)

    def prepare_attempt(self, step: TaskStep, index: int, rng: np.random.Generator) -> Attempt:
        item = self.plate.item(step.info["item"])
        if self.camera_view is not None:
            return Attempt(step, index, observation=self._camera_perception(item, step.skill, rng))
        ideal = ideal_action(item, step.skill, self.options.acquisition)
        perception = self.estimator.estimate(ideal, step.skill, self.options.food_types[item.food],
                                             self.crops[item.name], rng)
        return Attempt(step, index, observation=perception)

    def _camera_perception(self, item: FoodItem, skill: str, rng: np.random.Generator) -> Perception:
        """The estimate on the camera's crop of ``item``: its passes in crop pixels, the action
        and the point variance in the plate frame [m, m²] (:mod:`.camera_view`). The estimator
        draws from a stream of its own, seeded by one draw of the attempt's."""
        view = self.camera_view
        crop = view.view(item)
        own = np.random.default_rng(int(rng.integers(2**63)))
        est, action, variance_m2, _ = view.estimate(crop, skill, f"{skill} the {item.name.replace('_', ' ')}", own)
        return Perception(skill, est.point_passes, est.angle_passes, action, variance_m2, est.angle_variance, crop)

    def _shown(self, attempt: Attempt) -> dict[str, Any]:
        """The item in plain words and the whole plate with it ringed, beside every question (with
        a camera: the camera's picture of the plate, from the crop's frame)."""
        item = self.plate.item(attempt.step.info["item"])
        if self.camera_view is not None:  # the same frame as the crop, the item outlined
            from .camera_view import plate_context

            return {"subject": item.name.replace("_", " "),
                    "context_image": plate_context(attempt.observation.crop, self.plate)}
        return {"subject": item.name.replace("_", " "), "context_image": self._plate_image(item)}

    @content("shape_mcq")
    def _shape_question(self, query: InteractionType, attempt: Attempt) -> QueryRequest:
        step = attempt.step
        item = self.plate.item(step.info["item"])
        shapes = list(self.options.shapes)
        return QueryRequest(query, step, attempt.index, feeding_prompt(self.options, query, step.skill), options=shapes,
                            image=attempt.observation.crop.image, fields={"options": shapes}, truth=item.shape,
                            **self._shown(attempt))

    @content("draw_points")
    def _drawing(self, query: InteractionType, attempt: Attempt) -> QueryRequest:
        step = attempt.step
        item = self.plate.item(step.info["item"])
        crop = attempt.observation.crop  # the drawn crop, or the camera's
        prompt = feeding_prompt(self.options, query, step.skill)
        shown = self._shown(attempt)
        ideal = ideal_action(item, step.skill, self.options.acquisition)
        pixels = crop.to_px(ideal.points).tolist()
        spots = {"candidates": self._candidates(item) if self.camera_view is None else
                 mask_candidates(crop.mask, self.options.render.crop_px / 6, at_least=2 if item.skill == "scoop" else 1)}
        if self.camera_view is not None:  # a tap where the camera measured no depth is asked again
            shown["check"] = lambda value, crop=crop, item=item: self._depth_problem(value, crop, item)
        if step.skill == "scoop":
            return QueryRequest(query, step, attempt.index, prompt, image=crop.image,
                                fields={"points": 2, **spots}, truth={"points": pixels}, **shown)
        return QueryRequest(query, step, attempt.index, prompt, image=crop.image,
                            fields={"points": 1, "angle": True, **spots, "directions": list(LINE_DIRECTIONS),
                                    "angle_prompt": ANGLE_PROMPT},
                            truth={"points": pixels, "angle": crop.angle_to_image(ideal.angle)}, **shown)

    def _depth_problem(self, value: Any, crop, item: FoodItem) -> str | None:
        """Why a drawn answer on the camera's crop cannot be used, said to the person, or None:
        a point (of the first one or two the skill needs) with no depth measured within
        ``depth_search_px`` of it, or off the camera's picture (the question's ``check``; the
        tablet asks again with it)."""
        try:
            pixels = np.asarray(value.get("points", []), dtype=float).reshape(-1, 2)
        except (AttributeError, TypeError, ValueError):
            return None  # (malformed answers are the tablet's to refuse)
        needed = 2 if item.skill == "scoop" else 1
        what = item.name.replace("_", " ")
        for k, pixel in enumerate(pixels[:needed]):
            try:
                crop.to_base(pixel, crop.depth_search_px)
            except NoDepth:
                which = "" if needed == 1 else (" first", " second")[k]
                return (f"The camera could not tell how far away the{which} spot you tapped is, so the robot "
                        f"cannot reach for it. Please tap again, on the {what} itself.")
        return None

    def _candidates(self, item: FoodItem) -> list[list[float]]:
        """Spots on ``item``'s crop a person can choose instead of pointing precisely (from its
        mask, a sixth of the crop apart, two at least for a scoop; worked out once per item)."""
        cache = self.__dict__.setdefault("_spots", {})
        if item.name not in cache:
            cache[item.name] = mask_candidates(self.crops[item.name].mask, self.options.render.crop_px / 6,
                                               at_least=2 if item.skill == "scoop" else 1)
        return [list(p) for p in cache[item.name]]

    def _plate_image(self, item: FoodItem) -> np.ndarray:
        """The whole plate with ``item`` ringed (drawn once per item and picture options, then
        kept, read-only)."""
        cache = self.__dict__.setdefault("_plate_images", {})
        if item.name not in cache:
            cache[item.name] = _drawn(("plate", item.name, *self._drawn_from), lambda: _read_only(render_plate(
                self.plate, self.options.food_types, self.options.render, self.options.geometry, highlight=item)))
        return cache[item.name]

    def execute(self, attempt: Attempt, answer: Answer | None, rng: np.random.Generator) -> AttemptResult:
        """Plan and judge the attempt; ``reason`` is one line for the step table (reach, whose
        point, outcome) also on success.

        ``info``: ``item``, ``food``, ``source`` (``"estimated"`` or ``"drawn"``), ``points_m``
        (contact points in base_link, (P, 3) [m]), ``angle_rad`` (utensil roll), ``point_error_m``
        and ``angle_error_rad`` (against the ideal action), ``inside_region``, ``angle_ok``,
        ``reach_ok``, ``approach_ik_error_m``, ``trajectory_s`` (planned duration [s]),
        ``slipped``, the estimate's ``point_variance_m2``, ``angle_variance_rad2`` and ``in_mask``
        (None where not checked), ``answer_note`` when a drawn answer was not used as given, and
        ``bite`` when the person chose the bite's size (``bite_size``).
        """
        o = self.options
        step = attempt.step
        item = self.plate.item(step.info["item"])
        perception: Perception = attempt.observation
        # the bite size the person chose (bite_size), passed on with the motion for the robot's
        # controller; the simulated acquisition does not model how much food a bite takes
        bite = {"bite": step.info["bite"]} if "bite" in step.info else {}
        # Drawn first, whatever the path, so that every policy meets the same slips.
        slipped = bool(rng.random() < o.acquisition.slip_probability)
        action, source, note = perception.action, "estimated", ""
        if answer is not None and answer.correct is not False:
            drawn, note = self._drawn_action(answer, perception)
            if drawn is not None:
                action, source = drawn, "drawn"
        verdict = judge(action, item, step.skill, o.acquisition, o.geometry)
        contact = self.plate.to_base(action.points) + [0.0, 0.0, o.execution.contact_height_m]
        motion = self.planner.plan(step.skill, contact, action.angle)
        moved = None
        if motion.ok:  # the arm moves (a plan that failed is never sent), from where the last motion left it
            chain, ex = self.planner.chain, o.execution
            here = self.driver.positions(chain.joint_names) if self.driver is not None else None
            segments = from_where_the_arm_is(chain, here, motion.segments, cart_speed_cap=ex.cart_speed_cap_m_s,
                                             frame=UTENSIL_FRAME, dt=ex.dt_s)
            moved = self.move(Motion(step.skill, chain.joint_names, segments, {
                "item": item.name, "food": item.food, "source": source, "points_m": contact.tolist(),
                "angle_rad": float(action.angle), **bite}, step.target))
            if moved.stopped:
                return AttemptResult.stopped_motion(moved)
        assessment = self.confidence_model.assess(perception)
        acquired = motion.ok and verdict.acquired and not (moved is not None and moved.failed)
        info: dict[str, Any] = {
            "item": item.name, "food": item.food, "source": source,
            "points_m": contact.tolist(), "angle_rad": float(action.angle),
            "point_error_m": verdict.point_error_m, "angle_error_rad": verdict.angle_error_rad,
            "inside_region": verdict.inside_region, "angle_ok": verdict.angle_ok,
            "reach_ok": motion.ok, "approach_ik_error_m": float(motion.approach_ik_error_m),
            "trajectory_s": float(motion.duration), "trajectory": motion.display(),
            "slipped": slipped and acquired,
            "point_variance_m2": perception.point_variance, "angle_variance_rad2": perception.angle_variance,
            "in_mask": assessment.in_mask,
        }
        if note:
            info["answer_note"] = note
        if self.camera_view is not None:  # the frame this decision used
            info["frame"] = perception.crop.frame.record()
        info.update(bite)
        success = acquired and not slipped
        reason = self._reason(item, step.skill, source, motion.reason, verdict, motion.duration, success)
        if moved is not None and moved.failed:
            info["motion_failed"] = moved.reason
            reason = f"{item.name}: the arm's {step.skill} failed ({moved.reason})"
        return AttemptResult(success, used_answer=source == "drawn", reason=reason, info=info)

    def safe_motion(self, attempt: Attempt, stopped: MotionOutcome) -> Motion | None:
        """From where a stopped motion left the arm back above the plate: the utensil straight
        up to the approach height over the plate (when it is lower), then a joint move to the
        home pose. None when the arm is home already or where it is is unknown."""
        chain, o = self.planner.chain, self.options.execution
        clear = self.plate.centre[2] + o.contact_height_m + o.approach_height_m

        def rise(q: np.ndarray) -> tuple[float, float, float]:
            return 0.0, 0.0, max(0.0, clear - float(chain.fk(q, UTENSIL_FRAME)[2, 3]))

        plan = retreat_from_stop(chain, stopped.positions, self.planner.home, rise, frame=UTENSIL_FRAME,
                                 cart_speed_cap=o.cart_speed_cap_m_s, dt=o.dt_s, max_step=o.max_step_m,
                                 max_rot_step=o.max_rot_step_rad)
        if plan is None:
            return None
        return Motion.from_plan(plan, "safe", chain.joint_names, {"item": attempt.step.info.get("item")},
                                attempt.step.target)

    def _reason(self, item: FoodItem, skill: str, source: str, motion_reason: str, verdict: Judgement,
                duration: float, success: bool) -> str:
        """One line for the step table: reach, where the point came from and the outcome."""
        tolerance = self.options.acquisition.angle_tolerance_rad[item.shape]
        if motion_reason:
            return f"{item.name}: {motion_reason}"
        reach = f"reach ok, {source} point"
        if not verdict.inside_region:
            return f"{item.name}: {reach} outside the acquirable region ({verdict.point_error_m * 1e3:.1f} mm off)"
        if not verdict.angle_ok:
            return (f"{item.name}: {reach} in region, angle off by {abs(verdict.angle_error_rad):.2f} rad "
                    f"(tolerance {tolerance:.2f})")
        if not success:
            return f"{item.name}: {reach} in region, the bite slipped off"
        return (f"{item.name}: {reach} in region, {_VERB[skill]} in {duration:.1f} s "
                f"({verdict.point_error_m * 1e3:.1f} mm, {abs(verdict.angle_error_rad):.2f} rad off)")

    def _drawn_action(self, answer: Answer, perception: Perception) -> tuple[Action | None, str]:
        """The action a drawn answer gives (image points and angle mapped back to the plate), or
        ``None`` and why it was not usable; an angle left out is taken from the estimate."""
        value = answer.value if isinstance(answer.value, dict) else {}
        try:
            pixels = np.asarray(value.get("points", []), dtype=float).reshape(-1, 2)
        except (TypeError, ValueError):
            return None, "answer ignored: points are not (u, v) pairs"
        needed = 2 if perception.skill == "scoop" else 1
        if len(pixels) < needed:
            return None, f"answer ignored: {needed} point(s) needed, got {len(pixels)}"
        if not np.all(np.isfinite(pixels)):
            return None, "answer ignored: points are not finite"
        try:
            points = perception.crop.from_px(pixels[:needed])
        except NoDepth as exc:  # a drawn point on the camera's picture where it measured no depth
            return None, f"answer ignored: {exc}"
        if perception.skill == "scoop":
            return Action.scoop(points[0], points[1]), ""
        angle = value.get("angle")
        if isinstance(angle, (int, float)) and np.isfinite(angle):
            if self.camera_view is not None:  # turned where it was drawn, on the camera's view
                return Action(points, perception.crop.angle_from_image(float(angle), pixels[0])), ""
            return Action(points, perception.crop.angle_from_image(float(angle))), ""
        return Action(points, perception.action.angle), "angle from the estimate"
