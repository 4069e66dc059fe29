import numpy as np

from empc_core.domain import Attempt, TaskStep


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


def test_spray_and_smooth_confidence(hair_domain):
    d = hair_domain
    rng = np.random.default_rng(0)
    d.task_plan(rng)
    step = TaskStep(1, "detangle_spray", "crown", {"section": "crown"})
    assert d.confidence_model.confidence(d.prepare_attempt(step, 0, rng), rng) == 1.0
    d.tangle.level["crown"] = 1.0
    step = TaskStep(1, "smooth", "crown", {"section": "crown"})
    assert d.confidence_model.confidence(d.prepare_attempt(step, 0, rng), rng) == 0.0
