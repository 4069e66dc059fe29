"""In assembly the answer to the engagement-only part choice never assists an attempt; each
task-assistive query reaches ``execute`` exactly at the skills it assists."""

import pytest

from empc_core.config import parse_run_config
from empc_core.domain import Answer
from empc_core.runner import build_session
from empc_core.testing import assistance_seen

ASSISTS = {"mark_alignment": {"pick", "align", "insert", "fasten"}, "confirm_alignment": {"verify"}}


def session(steps: int = 5):
    return build_session(parse_run_config({"domain": {"name": "assembly"}, "task": {"steps": steps}}))


def test_the_part_choice_never_assists():
    s = session()
    assert s.domain.queries.get("choose_part").engagement_only
    seen = assistance_seen(s, "choose_part")
    assert len(seen) >= 5 and all(answered for _, answered, _ in seen)
    assert all(answer is None for _, _, answer in seen)


@pytest.mark.slow
def test_assistive_answers_reach_execute_exactly_at_their_skills():
    for query, skills in ASSISTS.items():
        seen = assistance_seen(session(), query)
        assert {s for s, _, _ in seen} == {"pick", "align", "insert", "fasten", "verify"}
        for skill, answered, answer in seen:
            assert answered
            if skill in skills:
                assert isinstance(answer, Answer) and answer.query == query
            else:
                assert answer is None
