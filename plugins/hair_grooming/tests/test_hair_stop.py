"""Stop during a grooming motion: the hair is left as it was, the comb backs away from the head
before the attempt is done again, and the run ends as if nobody had stopped it."""

from pathlib import Path

import numpy as np

from empc_core.config import load_run_config
from empc_core.drivers import MotionOutcome, SimulatedDriver, SimulatedDriverOptions
from empc_core.runner import build_session
from empc_core.testing import EventRecorder, StopDuringMotion
from empc_hair_grooming.execution import TOOL_FRAME

CONFIG = Path(__file__).resolve().parents[3] / "configs" / "hair_grooming.yaml"


def session(timing, steps=3, **options):
    cfg = load_run_config(CONFIG)
    cfg = cfg.model_copy(update={"task": cfg.task.model_copy(update={"steps": steps})})
    s = build_session(cfg, str(CONFIG), extra_observers=[EventRecorder()])
    s.driver = SimulatedDriver(SimulatedDriverOptions(timing=timing, **options))
    return s


def test_a_stopped_grooming_motion_changes_no_hair_and_the_run_ends_the_same():
    stopped = session("real_time", speed=20.0)
    stopper = StopDuringMotion(stopped, after_s=0.1, presses=2)
    stopped.observers.append(stopper)
    tangle = []
    execute = stopped.domain.execute

    def watched(attempt, answer, rng):
        before = dict(stopped.domain.tangle.level)
        result = execute(attempt, answer, rng)
        tangle.append((result.stopped, before, dict(stopped.domain.tangle.level)))
        return result

    stopped.domain.execute = watched
    result = stopped.run(3)
    assert len(stopper.stopped) == 2
    assert any(s for s, _, _ in tangle)
    assert all(before == after for s, before, after in tangle if s)  # a stopped motion groomed nothing
    plain = session("instant")
    unstopped = plain.run(3)
    assert result.steps == unstopped.steps and result.metrics == unstopped.metrics
    assert stopped.domain.tangle.level == plain.domain.tangle.level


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
