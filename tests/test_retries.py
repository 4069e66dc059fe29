"""The retry counts' one rule (empc_core.retries), by hand."""

from empc_core.retries import count_step, step_flags


def test_a_steps_flags_come_from_its_first_attempt_and_its_forced_queries():
    # first attempt at τ_c exactly counts as low; a forced decision that asks nothing does not count
    assert step_flags([(0, 0.5, False, None), (1, 0.2, True, None)], tau_c=0.5) == (True, False)
    # a low confidence on a retry is not the first attempt's
    assert step_flags([(0, 0.51, False, None), (1, 0.1, True, "draw")], tau_c=0.5) == (False, True)
    assert step_flags([], tau_c=0.5) == (False, False)


def test_count_step_adds_one_step_of_the_skill():
    counts = {}
    count_step(counts, "acquire", low=True, forced=True)
    count_step(counts, "acquire", low=True, forced=False)
    count_step(counts, "transfer", low=False, forced=True)
    assert counts == {"acquire": (2, 1, 2, 1), "transfer": (1, 1, 0, 0)}
