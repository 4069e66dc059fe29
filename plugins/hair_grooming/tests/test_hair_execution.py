import json

import numpy as np
import pytest

from empc_core.domain import Answer, DomainContext, TaskStep
from empc_hair_grooming.domain import HairGroomingDomain
from empc_hair_grooming.execution import TOOL_FRAME


def _comb_attempt(domain, section, seed=0):
    domain.task_plan(np.random.default_rng(seed))
    step = TaskStep(1, "comb", f"{section}_1", {"section": section})
    domain.tangle.level[section] = 0.0  # no snag: the outcome is the stroke's and the reach's
    return domain.prepare_attempt(step, 0, np.random.default_rng(seed))


def _drawn(domain, section, points):
    return Answer("draw_stroke", {"points": domain.views[section].to_px(points).tolist()}, "test")


def test_good_drawn_stroke_succeeds_within_limits(hair_domain):
    for section in hair_domain.head.sections:
        attempt = _comb_attempt(hair_domain, section)
        result = hair_domain.execute(attempt, _drawn(hair_domain, section, hair_domain.ideal[section]),
                                     np.random.default_rng(1))
        assert result.success and result.used_answer, result.reason
        assert result.info["quality"] > 0.95
        json.dumps(result.info)
        traj = result.info["trajectory"]
        q = np.array(traj["positions"])
        chain = hair_domain.planner.chain
        assert q.shape[1] == 7 and np.all(np.diff(traj["times"]) > 0)
        assert np.all(np.diff(traj["times"]) <= 0.1 + 1e-9)
        assert np.all(chain.within_limits(q, tol=1e-9))
        # the comb ends the act phase lifted above the stroke's end
        end = chain.fk(q[-1], TOOL_FRAME)[:3, 3]
        assert abs(np.linalg.norm(end - hair_domain.head.centre) - hair_domain.head.radius - 0.04) < 2e-3


def test_reversed_stroke_fails_with_reason(hair_domain):
    section = "crown"
    attempt = _comb_attempt(hair_domain, section)
    result = hair_domain.execute(attempt, _drawn(hair_domain, section, hair_domain.ideal[section][::-1]),
                                 np.random.default_rng(1))
    assert not result.success and "off the hair's direction" in result.reason


def test_stroke_off_the_section_or_head_fails(hair_domain):
    section = "back_left"
    attempt = _comb_attempt(hair_domain, section)
    other = hair_domain.ideal["back_right"]
    result = hair_domain.execute(attempt, _drawn(hair_domain, section, other), np.random.default_rng(1))
    assert not result.success and "outside the section" in result.reason
    off = Answer("draw_stroke", {"points": [[0.0, 0.0], [1.0, 1.0]]}, "test")
    result = hair_domain.execute(attempt, off, np.random.default_rng(1))
    assert result.info["answer_note"].startswith("answer ignored") and result.info["source"] == "planned"


@pytest.mark.slow
def test_unreachable_head_is_a_failed_attempt(hair_options):
    far = HairGroomingDomain(hair_options(head={"centre_m": [1.6, 0.0, 0.2]}), DomainContext(steps=6))
    plan = far.task_plan(np.random.default_rng(0))
    for step in list(plan)[:3]:
        result = far.execute(far.prepare_attempt(step, 0, np.random.default_rng(0)), None, np.random.default_rng(0))
        assert not result.success and "out of reach of kinova_gen3" in result.reason
        assert result.info["reach_ok"] is False and result.info["trajectory"] == {"times": [], "positions": []}
        json.dumps(result.info)


def test_scene_objects(hair_domain):
    shapes = [o["shape"] for o in hair_domain.scene_objects]
    assert shapes[0] == "sphere" and len(shapes) == 1 + len(hair_domain.head.sections)
    assert hair_domain.robot == "kinova_gen3" and len(hair_domain.robot_home) == 7
