"""An engagement-only answer never assists an attempt (paper eq. 6: only a task-assistive query
helps the skill it is for); a task-assistive answer reaches ``Domain.execute`` exactly at the
skills it assists. Checked here on the YAML domain; each plugin checks its own domain."""

from __future__ import annotations

from pathlib import Path

import pytest

from empc_core.config import load_run_config, parse_run_config
from empc_core.defaults import deep_merge
from empc_core.domain import Answer
from empc_core.runner import build_session
from empc_core.testing import assistance_seen

ROOT = Path(__file__).resolve().parents[1]
MEAL = ROOT / "configs" / "meal_prep.yaml"


def meal_session(**over):
    cfg = load_run_config(MEAL)
    return build_session(parse_run_config(deep_merge(cfg.model_dump(), over)) if over else cfg, str(MEAL))


@pytest.mark.parametrize("seed", [0, 1])
def test_an_engagement_only_answer_never_reaches_execute(seed):
    session = meal_session()
    assert session.domain.queries.get("pick_spice").engagement_only
    seen = assistance_seen(session, "pick_spice", seed)
    assert len(seen) >= 10 and all(answered for _, answered, _ in seen)  # every query was answered
    assert all(answer is None for _, _, answer in seen)


def test_an_engagement_only_answer_leaves_the_outcome_to_the_skill():
    # p_success 0 everywhere and p_assisted 1: an attempt succeeds only if it was assisted, so
    # asking the engagement-only query fails every attempt, asking an assistive one does not
    session = meal_session(domain={"options": {"p_success": 0.0}}, task={"steps": 6})
    result_fail = []
    orig = session.domain.execute

    def keep(attempt, answer, rng):
        r = orig(attempt, answer, rng)
        result_fail.append((attempt.step.skill, r.success, r.used_answer))
        return r

    session.domain.execute = keep
    assistance_seen(session, "pick_spice")
    assert result_fail and all(not ok and not used for _, ok, used in result_fail)
    result_fail.clear()
    assistance_seen(session, "mark_cut_line")
    by_skill = {}
    for skill, ok, used in result_fail:
        by_skill.setdefault(skill, set()).add((ok, used))
    assert by_skill["cut"] == {(True, True)}
    assert by_skill["stir"] == by_skill["plate"] == {(False, False)}


def test_a_task_assistive_answer_reaches_execute_only_at_the_skills_it_assists():
    seen = assistance_seen(meal_session(), "confirm_done")
    skills = {skill for skill, _, _ in seen}
    assert skills == {"cut", "stir", "plate"}
    for skill, answered, answer in seen:
        assert answered
        if skill in ("stir", "plate"):
            assert isinstance(answer, Answer) and answer.query == "confirm_done"
        else:
            assert answer is None
