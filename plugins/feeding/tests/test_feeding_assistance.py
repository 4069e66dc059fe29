"""In the feeding domain an answer to the engagement-only shape question never assists an
attempt; a drawing (task-assistive for every skill) always reaches ``execute``."""

import pytest

from empc_core.config import parse_run_config
from empc_core.domain import Answer
from empc_core.runner import build_session
from empc_core.testing import assistance_seen


def session(model: str, steps: int):
    cfg = {"domain": {"name": "feeding", "options": {"model": model}}, "task": {"steps": steps}}
    return build_session(parse_run_config(cfg))


@pytest.mark.parametrize("model, steps", [("abstract", 10), ("embodied", 4)])
def test_the_shape_question_never_assists(model, steps):
    s = session(model, steps)
    assert s.domain.queries.get("shape_mcq").engagement_only
    seen = assistance_seen(s, "shape_mcq")
    assert len(seen) >= steps and all(answered for _, answered, _ in seen)
    assert all(answer is None for _, _, answer in seen)


@pytest.mark.parametrize("model, steps", [("abstract", 10), ("embodied", 4)])
def test_a_drawing_always_assists(model, steps):
    seen = assistance_seen(session(model, steps), "draw_points")
    assert len(seen) >= steps
    assert all(isinstance(answer, Answer) and answer.query == "draw_points" for _, _, answer in seen)
