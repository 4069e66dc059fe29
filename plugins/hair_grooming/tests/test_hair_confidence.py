import numpy as np
import pytest

from empc_core.domain import Attempt, TaskStep


@pytest.mark.timeout(600)
@pytest.mark.slow
def test_confidence_is_binary_and_predicts_comb_success(hair_domain):
    d = hair_domain
    sections = list(d.head.sections)
    outcomes = {0.0: [], 1.0: []}
    for seed in range(300):
        rng = np.random.default_rng(seed)
        d.task_plan(rng)
        section = sections[seed % len(sections)]
        step = TaskStep(1, "comb", section, {"section": section})
        attempt = d.prepare_attempt(step, 0, rng)
        c = d.confidence_model.confidence(attempt, rng)
        assert c in (0.0, 1.0)
        outcomes[c].append(d.execute(attempt, None, rng).success)
    assert len(outcomes[0.0]) > 20 and len(outcomes[1.0]) > 20
    assert np.mean(outcomes[1.0]) > np.mean(outcomes[0.0]) + 0.2


def test_spray_and_smooth_are_always_confident_as_their_floor_says(hair_domain):
    # no answer can prevent a clogged nozzle or a snag on the tangle left, and no query assists
    # either skill: their confidence is 1 even on a matted section, and the floor promises it
    d = hair_domain
    rng = np.random.default_rng(0)
    d.task_plan(rng)
    d.tangle.level["crown"] = 1.0
    for skill in ("detangle_spray", "smooth"):
        step = TaskStep(1, skill, "crown", {"section": "crown"})
        for _ in range(20):
            attempt = d.prepare_attempt(step, 0, rng)
            assert attempt.observation.tangle_estimate > 0.6  # the detector sees the tangle
            assert d.confidence_model.confidence(attempt, rng) == 1.0
        assert d.confidence_model.floor(skill) == 1.0
        assert not d.queries.task_assistive(skill)
    assert d.confidence_model.floor("comb") == 0.0
    assert [q.name for q in d.queries.task_assistive("comb")] == ["draw_stroke"]
