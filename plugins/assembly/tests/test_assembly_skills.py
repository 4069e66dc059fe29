import json

import numpy as np
import pytest

from empc_core.domain import Answer
from empc_core.plugins import load_robot


def _step(domain, skill, part="peg_1", seed=0):
    plan = domain.task_plan(np.random.default_rng(seed))
    return next(s for s in plan if s.skill == skill and s.info["part"] == part), plan


def _run_to(domain, plan, target, seed=0):
    """Runs the plan's steps before ``target`` with exact marked points (so they succeed)."""
    for step in plan:
        if step is target:
            return
        a = domain.prepare_attempt(step, 0, np.random.default_rng([seed, step.index]))
        ans = _truth_answer(domain, a)
        assert domain.execute(a, ans, np.random.default_rng([seed, step.index, 1])).success, step


def _truth_answer(domain, attempt):
    kind = {"verify": "confirm_alignment"}.get(attempt.step.skill, "mark_alignment")
    req = domain.query_request(domain.queries.get(kind), attempt)
    return Answer(kind, req.truth, "test")


def test_align_succeeds_at_the_marked_point_and_fails_at_a_wrong_one(make_domain):
    d = make_domain(execution={"settle_sigma_m": 0.0})
    step, plan = _step(d, "align")
    _run_to(d, plan, step)
    attempt = d.prepare_attempt(step, 0, np.random.default_rng(3))
    req = d.query_request(d.queries.get("mark_alignment"), attempt)
    assert req.fields == {"points": 1} and req.image.shape == (160, 160, 3)
    good = d.execute(attempt, Answer("mark_alignment", req.truth, "test"), np.random.default_rng(4))
    assert good.success and good.used_answer and good.info["source"] == "marked"
    assert good.info["error_m"] < 1e-9
    (u, v), = req.truth["points"]
    wrong = {"points": [[u + 20, v]]}  # 20 px = 10 mm off
    bad = d.execute(attempt, Answer("mark_alignment", wrong, "test"), np.random.default_rng(4))
    assert not bad.success and "off the hole" in bad.reason
    json.dumps(good.info), json.dumps(bad.info)


@pytest.mark.slow
def test_insert_then_verify_yes_and_no(make_domain):
    d = make_domain(execution={"settle_sigma_m": 0.0})
    step, plan = _step(d, "verify")
    _run_to(d, plan, step)
    key = step.info["key"]
    part = d.scene.part("peg_1")
    assert d.state.get(key).in_place(part)
    attempt = d.prepare_attempt(step, 0, np.random.default_rng(7))
    req = d.query_request(d.queries.get("confirm_alignment"), attempt)
    assert req.truth is True
    yes = d.execute(attempt, Answer("confirm_alignment", True, "test"), np.random.default_rng(8))
    assert yes.success and yes.used_answer and "in place" in yes.reason
    # Knock the part out of place: the truth flips, a "yes" fails, a "no" makes the robot re-seat it.
    d.state.get(key).offset = np.array([0.006, 0.0, 0.0])
    attempt = d.prepare_attempt(step, 1, np.random.default_rng(9))
    assert d.query_request(d.queries.get("confirm_alignment"), attempt).truth is False
    wrong_yes = d.execute(attempt, Answer("confirm_alignment", True, "test"), np.random.default_rng(10))
    assert not wrong_yes.success and "judged it aligned" in wrong_yes.reason
    no = d.execute(attempt, Answer("confirm_alignment", False, "test"), np.random.default_rng(10))
    assert no.used_answer and "re-seated" in no.reason
    assert no.success == d.state.get(key).in_place(part)
    assert np.hypot(*d.state.get(key).offset[:2]) < 0.006


def test_unreachable_part_is_a_failed_attempt_with_a_reason(make_domain):
    d = make_domain(parts=[{"name": "far", "kind": "peg", "position": [2.0, 0.0], "hole": "peg_hole"}])
    step, _ = _step(d, "pick", part="far")
    attempt = d.prepare_attempt(step, 0, np.random.default_rng(0))
    result = d.execute(attempt, None, np.random.default_rng(1))
    assert not result.success and "out of reach" in result.reason
    assert result.info["reach_ok"] is False
    # and the steps after it fail with their own reason instead of raising
    align = next(s for s in d.task_plan(np.random.default_rng(0)) if s.skill == "align")
    r = d.execute(d.prepare_attempt(align, 0, np.random.default_rng(0)), None, np.random.default_rng(1))
    assert not r.success and "not holding" in r.reason
    json.dumps(result.info)


@pytest.mark.slow
def test_trajectories_stay_within_the_joint_limits(make_domain):
    d = make_domain()
    chain = load_robot("kinova_gen3")
    plan = d.task_plan(np.random.default_rng(0))
    seen = 0
    for step in plan:
        attempt = d.prepare_attempt(step, 0, np.random.default_rng(step.index))
        result = d.execute(attempt, _truth_answer(d, attempt), np.random.default_rng([step.index, 1]))
        traj = result.info["trajectory"]
        if traj["times"]:
            seen += 1
            q = np.array(traj["positions"])
            assert q.shape == (len(traj["times"]), chain.dof)
            assert np.all(chain.within_limits(q, tol=1e-9))
            assert np.all(np.diff(traj["times"]) > 0) and np.allclose(np.diff(traj["times"])[:-1].max(), 0.1)
    assert seen == len(plan)


def test_plan_cycles_and_truncates(make_domain):
    d = make_domain(steps=20)
    plan = d.task_plan(np.random.default_rng(0))
    assert len(plan) == 20
    assert [s.info["round"] for s in plan].count(1) == 6
    first = [s for s in plan if s.info["round"] == 0]
    for name in ("peg_1", "bracket_1", "screw_1"):
        skills = [s.skill for s in first if s.info["part"] == name]
        assert skills == ["pick", "align", "insert"] + (["fasten"] if name != "peg_1" else []) + ["verify"]
    assert len(make_domain(steps=3).task_plan(np.random.default_rng(0))) == 3


def test_choose_part_query_and_scene_objects(make_domain):
    d = make_domain()
    plan = d.task_plan(np.random.default_rng(0))
    attempt = d.prepare_attempt(plan[0], 0, np.random.default_rng(0))
    req = d.query_request(d.queries.get("choose_part"), attempt)
    assert req.truth == plan[0].info["part"] and set(req.options) == {"peg_1", "bracket_1", "screw_1"}
    assert d.queries.get("choose_part").engagement_only
    assert d.robot == "kinova_gen3" and len(d.robot_home) == 7
    names = [o["name"] for o in d.scene_objects]
    assert names[:2] == ["table", "fixture"] and {"peg_1", "bracket_1", "screw_1"} <= set(names)
    json.dumps(d.scene_objects)
