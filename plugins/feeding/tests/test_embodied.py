"""The embodied feeding domain: plan, attempts, tablet content, execution and whole runs."""

import dataclasses
import json

import numpy as np
import pytest

from empc_core.config import parse_run_config
from empc_core.domain import Answer, DomainContext
from empc_core.plugins import get_registry
from empc_core.responders import SimulatedUser, SimulatedUserOptions
from empc_core.runner import build_session
from empc_feeding.acquisition import Action, ideal_action
from empc_feeding.domain import FeedingDomain
from empc_feeding.embodied import EmbodiedFeedingDomain
from empc_feeding.perception import Perception


def first_attempt(domain, item_name, seed=0):
    step = next(s for s in domain.task_plan(np.random.default_rng(0)) if s.info["item"] == item_name)
    return domain.prepare_attempt(step, 0, np.random.default_rng(seed))


def with_action(attempt, action):
    return dataclasses.replace(attempt, observation=dataclasses.replace(attempt.observation, action=action))


def ideal(domain, item_name):
    item = domain.plate.item(item_name)
    return ideal_action(item, item.skill, domain.options.acquisition)


def drawn(domain, attempt, **noise):
    request = domain.query_request(domain.queries.get("draw_points"), attempt)
    return SimulatedUser(SimulatedUserOptions(**noise)).ask(request)


# ----------------------------------------------------------------- the model switch


def test_the_abstract_model_stays_the_default():
    registry = get_registry()
    assert isinstance(registry.create("domain", "feeding", {}, DomainContext(steps=3)), FeedingDomain)
    embodied = registry.create("domain", "feeding", {"model": "embodied"}, DomainContext(steps=3))
    assert isinstance(embodied, EmbodiedFeedingDomain) and embodied.name == "feeding"
    assert embodied.skills.names == ("skewer", "scoop", "twirl")
    assert embodied.queries.names == ("shape_mcq", "draw_points")


# ----------------------------------------------------------------- plan and attempts


def test_plan_visits_every_item_once_per_round(embodied_options):
    domain = EmbodiedFeedingDomain(embodied_options(), DomainContext(steps=10))
    plan = domain.task_plan(np.random.default_rng(4))
    names = [s.info["item"] for s in plan]
    assert len(plan) == 10 and [s.index for s in plan] == list(range(1, 11))
    assert sorted(names[:7]) == sorted(i.name for i in domain.plate.items)
    assert len(set(names[7:])) == 3
    for s in plan:
        item = domain.plate.item(s.info["item"])
        assert s.skill == item.skill and s.target == f"{item.name}_{s.index}" and s.info["shape"] == item.shape


def test_prepare_attempt_perceives_from_the_world_stream(thanksgiving):
    a = first_attempt(thanksgiving, "turkey", seed=5)
    b = first_attempt(thanksgiving, "turkey", seed=5)
    assert isinstance(a.observation, Perception) and a.latent == {}
    assert np.array_equal(a.observation.point_passes, b.observation.point_passes)
    assert not np.array_equal(a.observation.point_passes, first_attempt(thanksgiving, "turkey", 6).observation.point_passes)


# ----------------------------------------------------------------- tablet content


def test_draw_query_for_a_skewer_shows_the_crop_and_knows_point_and_angle(thanksgiving):
    attempt = first_attempt(thanksgiving, "green_beans")
    request = thanksgiving.query_request(thanksgiving.queries.get("draw_points"), attempt)
    crop = thanksgiving.crops["green_beans"]
    best = ideal(thanksgiving, "green_beans")
    assert request.prompt == "Tap where the fork should go in"
    assert request.image is crop.image and request.image.shape == (160, 160, 3)
    assert {k: request.fields[k] for k in ("points", "angle")} == {"points": 1, "angle": True}
    assert request.fields["candidates"] == [[93.3, 56.9], [80.0, 80.0], [66.7, 103.1]]  # along the bean
    assert [d["label"] for d in request.fields["directions"]] == ["Up and down", "Slanting up to the right",
                                                                  "Side to side", "Slanting up to the left"]
    assert np.allclose(request.truth["points"], crop.to_px(best.points))
    assert np.allclose(request.truth["points"], [[80.0, 80.0]])  # the item is at the crop's centre
    assert request.truth["angle"] == pytest.approx(crop.angle_to_image(best.angle))


def test_draw_query_for_a_scoop_asks_for_two_points(thanksgiving):
    attempt = first_attempt(thanksgiving, "mashed_potato")
    request = thanksgiving.query_request(thanksgiving.queries.get("draw_points"), attempt)
    assert request.prompt == "Tap where the spoon should start, then where it should end"
    assert request.fields["points"] == 2 and len(request.truth["points"]) == 2 and "angle" not in request.truth
    assert len(request.fields["candidates"]) >= 2 and "directions" not in request.fields


def test_shape_question_offers_the_shapes_and_knows_the_answer(thanksgiving):
    attempt = first_attempt(thanksgiving, "noodles")
    request = thanksgiving.query_request(thanksgiving.queries.get("shape_mcq"), attempt)
    assert request.prompt == "What shape is this food?"
    assert request.options == ["round", "square", "long", "irregular"] and request.truth == "irregular"
    assert request.image is thanksgiving.crops["noodles"].image


# ----------------------------------------------------------------- execution


@pytest.mark.parametrize("item", ["turkey", "mashed_potato", "green_beans", "noodles"])
def test_the_ground_truth_action_succeeds(thanksgiving, item):
    attempt = with_action(first_attempt(thanksgiving, item), ideal(thanksgiving, item))
    result = thanksgiving.execute(attempt, None, np.random.default_rng(0))
    assert result.success and not result.used_answer
    assert result.reason.startswith(f"{item}: reach ok, estimated point in region")
    info = result.info
    assert info["inside_region"] and info["angle_ok"] and info["reach_ok"] and info["source"] == "estimated"
    assert info["trajectory_s"] > 0 and info["point_error_m"] == 0.0
    json.dumps(info)


def test_a_point_outside_the_region_fails(thanksgiving):
    best = ideal(thanksgiving, "turkey")
    attempt = with_action(first_attempt(thanksgiving, "turkey"), Action(best.points + [0.025, 0.0], best.angle))
    result = thanksgiving.execute(attempt, None, np.random.default_rng(0))
    assert not result.success and result.info["reach_ok"] and not result.info["inside_region"]
    assert "outside the acquirable region (25.0 mm off)" in result.reason


def test_an_unreachable_target_fails_with_a_reason(thanksgiving):
    best = ideal(thanksgiving, "turkey")
    attempt = with_action(first_attempt(thanksgiving, "turkey"), Action(best.points + [1.5, 0.0], best.angle))
    result = thanksgiving.execute(attempt, None, np.random.default_rng(0))
    assert not result.success and "turkey: out of reach of kinova_gen3" in result.reason
    assert result.info["reach_ok"] is False and result.info["approach_ik_error_m"] > 0.5
    assert result.info["trajectory_s"] == 0.0
    json.dumps(result.info)


def test_a_slip_fails_an_otherwise_good_bite(embodied_options):
    domain = EmbodiedFeedingDomain(embodied_options(acquisition={"slip_probability": 1.0}), DomainContext(steps=7))
    attempt = with_action(first_attempt(domain, "turkey"), ideal(domain, "turkey"))
    result = domain.execute(attempt, None, np.random.default_rng(0))
    assert not result.success and result.info["slipped"] and "slipped off" in result.reason


def test_a_drawn_answer_replaces_the_estimate(thanksgiving):
    best = ideal(thanksgiving, "turkey")
    attempt = with_action(first_attempt(thanksgiving, "turkey"), Action(best.points + [0.04, 0.0], best.angle))
    answer = drawn(thanksgiving, attempt)
    result = thanksgiving.execute(attempt, answer, np.random.default_rng(0))
    assert answer.correct is True and result.success and result.used_answer and result.info["source"] == "drawn"
    assert result.info["points_m"][0][:2] == pytest.approx(thanksgiving.plate.to_base(best.points)[0, :2].tolist())


def test_a_drawn_angle_is_read_in_the_image_convention(thanksgiving):
    attempt = first_attempt(thanksgiving, "carrots")
    answer = drawn(thanksgiving, attempt)
    result = thanksgiving.execute(attempt, answer, np.random.default_rng(0))
    assert result.success and result.info["angle_error_rad"] == pytest.approx(0.0, abs=1e-12)
    # The same answer turned by a quarter turn on the screen crosses the carrot the wrong way.
    turned = Answer("draw_points", {**answer.value, "angle": answer.value["angle"] + np.pi / 2}, "terminal")
    assert not thanksgiving.execute(attempt, turned, np.random.default_rng(0)).info["angle_ok"]


def test_a_noisy_drawn_answer_is_still_used(thanksgiving):
    attempt = first_attempt(thanksgiving, "mashed_potato")
    answer = drawn(thanksgiving, attempt, point_noise_px=4.0, angle_noise_rad=0.1, seed=3)
    assert answer.correct is None
    result = thanksgiving.execute(attempt, answer, np.random.default_rng(0))
    assert result.used_answer and result.info["source"] == "drawn"
    start = thanksgiving.crops["mashed_potato"].from_px(answer.value["points"])[0]
    assert result.info["points_m"][0][:2] == pytest.approx(thanksgiving.plate.to_base([start])[0, :2].tolist())


def test_an_answer_without_an_angle_keeps_the_estimated_angle(thanksgiving):
    attempt = first_attempt(thanksgiving, "turkey")
    truth = thanksgiving.query_request(thanksgiving.queries.get("draw_points"), attempt).truth
    answer = Answer("draw_points", {"points": truth["points"]}, "terminal")
    result = thanksgiving.execute(attempt, answer, np.random.default_rng(0))
    assert result.used_answer and result.info["angle_rad"] == pytest.approx(attempt.observation.action.angle)
    assert result.info["answer_note"] == "angle from the estimate"


@pytest.mark.parametrize("value, note", [({"points": []}, "answer ignored: 2 point(s) needed, got 0"),
                                         ({"points": [[1.0, 2.0, 3.0]]}, "answer ignored: points are not (u, v) pairs"),
                                         ({"points": [[1.0, 2.0]]}, "answer ignored: 2 point(s) needed, got 1"),
                                         ("a circle", "answer ignored: 2 point(s) needed, got 0")])
def test_an_unusable_answer_falls_back_to_the_estimate(thanksgiving, value, note):
    attempt = first_attempt(thanksgiving, "mashed_potato")
    result = thanksgiving.execute(attempt, Answer("draw_points", value, "terminal"), np.random.default_rng(0))
    assert not result.used_answer and result.info["source"] == "estimated" and result.info["answer_note"] == note


# ----------------------------------------------------------------- whole runs


class JsonObserver:
    """Serialises every event with plain ``json.dumps``: no numpy value may reach the log."""

    def __init__(self):
        self.lines = []

    def on_event(self, event):
        self.lines.append(json.dumps(event))

    def close(self):
        pass


def run(policy="empc", seed=2, steps=12, plate="fruit_salad"):
    cfg = parse_run_config({
        "domain": {"name": "feeding", "options": {"model": "embodied", "plate": plate}},
        "policy": {"name": policy},
        "responder": {"name": "simulated_user", "options": {"point_noise_px": 4.0, "angle_noise_rad": 0.1}},
        "task": {"steps": steps}, "seed": seed,
    })
    observer = JsonObserver()
    result = build_session(cfg, extra_observers=[observer]).run()
    return result, [json.loads(line) for line in observer.lines]


@pytest.mark.slow
def test_an_embodied_run_records_every_step_and_logs_json():
    result, events = run()
    assert len(result.steps) == 12 and [s.t for s in result.steps] == list(range(1, 13))
    assert events[0]["event"] == "session_start" and events[0]["T"] == 12
    attempts = [e for e in events if e["event"] == "attempt"]
    assert attempts and all({"reach_ok", "inside_region", "trajectory_s", "points_m"} <= set(e["info"]) for e in attempts)
    assert all(e["reason"] for e in attempts)
    assert [e["t"] for e in events if e["event"] == "step_end"] == list(range(1, 13))


@pytest.mark.slow
def test_assisted_attempts_use_the_drawn_points():
    _, events = run(policy="always_query", steps=6, plate="thanksgiving")
    answers = [e for e in events if e["event"] == "answer"]
    assert answers and all(a["correct"] is None for a in answers)
    attempts = [e for e in events if e["event"] == "attempt"]
    assert all(e["assisted"] and e["info"]["source"] == "drawn" for e in attempts)


@pytest.mark.slow
def test_an_embodied_run_repeats_with_its_seed():
    assert run(seed=4, steps=5)[1] == run(seed=4, steps=5)[1]


def test_attempt_info_carries_a_display_trajectory_for_the_monitor():
    """The monitor animates ``info["trajectory"]``: strictly increasing times, 7 joints, the
    planned duration, inside the joint limits."""
    from empc_core.plugins import load_robot
    from empc_core.testing import EventRecorder

    recorder = EventRecorder()
    events = recorder.events
    cfg = parse_run_config({"domain": {"name": "feeding", "options": {"model": "embodied"}},
                            "task": {"steps": 2}, "seed": 4})
    session = build_session(cfg, extra_observers=[recorder])
    assert (session.domain.robot, len(session.domain.robot_home)) == ("kinova_gen3", 7)
    session.run()
    arm = load_robot("kinova_gen3")
    attempts = [e for e in events if e["event"] == "attempt" and e["info"]["reach_ok"]]
    assert attempts
    for e in attempts:
        traj = e["info"]["trajectory"]
        times, q = np.array(traj["times"]), np.array(traj["positions"])
        assert q.shape == (times.size, 7) and np.all(np.diff(times) > 0)
        assert times[0] == 0.0 and times[-1] == pytest.approx(e["info"]["trajectory_s"])
        assert np.all(arm.within_limits(q, tol=1e-9))


def test_scene_objects_show_the_plate_and_every_item_in_the_base_frame():
    cfg = parse_run_config({"domain": {"name": "feeding", "options": {"model": "embodied", "plate": "fruit_salad"}}})
    domain = build_session(cfg).domain
    plate = domain.plate
    objects = {o["name"]: o for o in domain.scene_objects}
    assert set(objects) == {"plate"} | {i.name for i in plate.items}
    assert objects["plate"]["shape"] == "cylinder" and objects["plate"]["radius"] == plate.radius
    for item in plate.items:
        o = objects[item.name]
        assert o["position"][:2] == pytest.approx([plate.centre[0] + item.pose[0], plate.centre[1] + item.pose[1]])
        assert o["shape"] == ("cylinder" if item.shape == "round" else "box")
    json.dumps(domain.scene_objects)


def test_a_question_names_its_item_and_shows_the_plate_for_the_tablet(thanksgiving):
    domain = thanksgiving
    attempt = first_attempt(domain, "mashed_potato")
    for query in domain.queries:
        request = domain.query_request(query, attempt)
        assert request.subject == "mashed potato"
        assert request.context_image.shape == (320, 320, 3) and request.context_image.dtype == np.uint8
    assert domain.status_words["scoop"].format(target="mashed potato") == "Scooping the mashed potato"


def test_after_a_stop_in_the_food_the_utensil_rises_straight_out_then_the_arm_goes_home():
    from empc_core.domain import Attempt, MotionOutcome, TaskStep
    from empc_core.robots.kinova_gen3 import HOME, UTENSIL_FRAME

    domain = _safe_motion_domain()
    item = domain.plate.items[0]
    o = domain.options.execution
    contact = domain.plate.to_base([item.pose[:2]]) + [0.0, 0.0, o.contact_height_m]
    plan = domain.planner.plan("skewer", contact, 0.3)
    act = dict(plan.segments)["act"]
    chain = domain.planner.chain
    heights = [chain.fk(q, UTENSIL_FRAME)[2, 3] for q in act.positions]
    q_low = act.positions[int(np.argmin(heights))]  # stopped with the fork in the food
    step = TaskStep(1, "skewer", f"{item.name}_1", {"item": item.name})
    safe = domain.safe_motion(Attempt(step, 0), MotionOutcome("stopped", positions=tuple(q_low)))
    assert [p for p, _ in safe.segments] == ["retreat", "home"]
    retreat = dict(safe.segments)["retreat"]
    start, end = (chain.fk(retreat.positions[i], UTENSIL_FRAME) for i in (0, -1))
    clear = domain.plate.centre[2] + o.contact_height_m + o.approach_height_m
    # straight up to the approach height, within the IK tolerance (1 mm)
    assert np.allclose(end[:2, 3], start[:2, 3], atol=1e-3) and np.isclose(end[2, 3], clear, atol=1e-3)
    assert start[2, 3] < clear - 0.05
    assert np.allclose(end[:3, :3], start[:3, :3], atol=1e-3)  # the fork keeps pointing down
    assert np.allclose(safe.at(safe.duration)[1], HOME, atol=1e-9)
    # from home there is nothing to do, and where the arm is unknown nothing is guessed
    assert domain.safe_motion(Attempt(step, 0), MotionOutcome("stopped", positions=tuple(HOME))) is None
    assert domain.safe_motion(Attempt(step, 0), MotionOutcome("stopped")) is None


def _safe_motion_domain():
    from empc_core.domain import DomainContext
    from empc_feeding.domain import FeedingOptions
    from empc_feeding.embodied import EmbodiedFeedingDomain

    return EmbodiedFeedingDomain(FeedingOptions.model_validate({"model": "embodied", "plate": "thanksgiving"}),
                                 DomainContext(steps=3))


def test_domains_of_the_same_plate_and_pictures_share_the_crops_and_plate_pictures_drawn_once(embodied_options):
    from empc_feeding.render import render_crop, render_plate

    options = embodied_options(plate="fruit_salad")
    one = EmbodiedFeedingDomain(options, DomainContext(steps=3))
    two = EmbodiedFeedingDomain(embodied_options(plate="fruit_salad"), DomainContext(steps=5))
    for item in one.plate.items:
        assert two.crops[item.name] is one.crops[item.name]
        fresh = render_crop(options.plate, item, options.food_types[item.food], options.render, options.geometry)
        assert fresh.image.tobytes() == one.crops[item.name].image.tobytes()
        assert fresh.mask.tobytes() == one.crops[item.name].mask.tobytes()
        picture = one._plate_image(item)
        assert two._plate_image(item) is picture and not picture.flags.writeable
        assert picture.tobytes() == render_plate(options.plate, options.food_types, options.render, options.geometry,
                                                 highlight=item).tobytes()
    # other picture options draw other pictures
    finer = EmbodiedFeedingDomain(embodied_options(plate="fruit_salad", render={"crop_px": 96}),
                                  DomainContext(steps=3))
    item = one.plate.items[0]
    assert finer.crops[item.name] is not one.crops[item.name]
    assert finer.crops[item.name].image.shape[0] == 96 != one.crops[item.name].image.shape[0]
