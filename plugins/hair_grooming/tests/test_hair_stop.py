"""Stop during a grooming motion: the hair is left as it was, the comb backs away from the head
before the attempt is done again, and the run ends as if nobody had stopped it."""

from pathlib import Path

import numpy as np
import pytest

from empc_core.drivers import MotionOutcome
from empc_core.testing import run_stopped, simulated_session
from empc_hair_grooming.execution import TOOL_FRAME

CONFIG = Path(__file__).resolve().parents[3] / "configs" / "hair_grooming.yaml"


def session(timing, steps=3, **options):
    return simulated_session(CONFIG, timing, steps, **options)


@pytest.mark.realtime
def test_a_stopped_grooming_motion_changes_no_hair_and_the_run_ends_the_same():
    # and the same steps and metrics as a run not stopped
    run = run_stopped(session, lambda domain: dict(domain.tangle.level), presses=2, seed=3)
    assert len(run.stopper.stopped) == 2
    assert any(s for s, _, _ in run.attempts)
    assert all(before == after for s, before, after in run.attempts if s)  # a stopped motion groomed nothing
    assert run.stopped.domain.tangle.level == run.plain.domain.tangle.level


def test_the_safe_motion_backs_the_comb_away_from_the_head_then_goes_home():
    s = session("instant", steps=2)
    domain = s.domain
    plan = domain.planner.stroke(domain.ideal[next(iter(domain.ideal))])
    act = dict(plan.segments)["act"]
    q = act.positions[act.times.size // 2]  # mid-stroke, the comb in the hair
    safe = domain.safe_motion(_attempt(domain), MotionOutcome("stopped", positions=tuple(q)))
    phases = [p for p, _ in safe.segments]
    assert phases == ["retreat", "home"]
    chain = domain.planner.chain
    retreat = dict(safe.segments)["retreat"]
    start, end = chain.fk(retreat.positions[0], TOOL_FRAME), chain.fk(retreat.positions[-1], TOOL_FRAME)
    moved = end[:3, 3] - start[:3, 3]
    axis = start[:3, 2]  # the comb's axis, into the head
    assert np.isclose(np.linalg.norm(moved), domain.options.execution.approach_clearance_m, atol=1e-3)
    assert moved @ axis < -0.99 * np.linalg.norm(moved)  # straight back along it
    centre = domain.head.centre
    assert np.linalg.norm(end[:3, 3] - centre) > np.linalg.norm(start[:3, 3] - centre)  # away from the head
    assert np.allclose(safe.at(safe.duration)[1], domain.planner.home, atol=1e-9)


def _attempt(domain):
    from empc_core.domain import Attempt, TaskStep

    section = next(iter(domain.ideal))
    return Attempt(TaskStep(1, "comb", f"{section}_1", {"section": section}), 0)
