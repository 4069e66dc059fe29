"""In hair grooming the answers to the engagement-only questions (choose_section, style_mcq)
never assist an attempt; a drawn stroke reaches ``execute`` at comb steps only."""

import pytest

from empc_core.config import parse_run_config
from empc_core.domain import Answer
from empc_core.runner import build_session
from empc_core.testing import assistance_seen


def session(steps: int = 6):
    return build_session(parse_run_config({"domain": {"name": "hair_grooming"}, "task": {"steps": steps}}))


@pytest.mark.slow
@pytest.mark.parametrize("query", ["choose_section", "style_mcq"])
def test_engagement_only_answers_never_assist(query):
    s = session()
    assert s.domain.queries.get(query).engagement_only
    seen = assistance_seen(s, query)
    assert len(seen) >= 6 and all(answered for _, answered, _ in seen)
    assert all(answer is None for _, _, answer in seen)


def test_a_drawn_stroke_assists_comb_steps_only():
    seen = assistance_seen(session(), "draw_stroke")
    skills = {skill for skill, _, _ in seen}
    assert "comb" in skills and skills - {"comb"}  # both kinds of step were met
    for skill, answered, answer in seen:
        assert answered
        if skill == "comb":
            assert isinstance(answer, Answer) and answer.query == "draw_stroke"
        else:
            assert answer is None
