"""Stop during an assembly motion: no part moves in the model, the tool rises before the attempt
is done again, and the run ends as if nobody had stopped it."""

from pathlib import Path

import numpy as np
import pytest

from empc_core.domain import Attempt, MotionOutcome, TaskStep
from empc_core.testing import run_stopped, simulated_session

CONFIG = Path(__file__).resolve().parents[3] / "configs" / "assembly.yaml"


def session(timing, steps=4, **options):
    return simulated_session(CONFIG, timing, steps, **options)


def snapshot(domain):
    return {k: (ps.held, None if ps.offset is None else tuple(ps.offset), ps.fastened)
            for k, ps in domain.state._parts.items()}


@pytest.mark.realtime
def test_a_stopped_assembly_motion_moves_no_part_and_the_run_ends_the_same():
    run = run_stopped(session, snapshot, presses=3)  # and the same steps and metrics as a run not stopped
    assert len(run.stopper.stopped) >= 2 and any(s for s, _, _ in run.attempts)
    for s, before, after in run.attempts:
        if s:  # a stopped attempt changed nothing but the (empty) entry of the part it looked at
            assert {k: v for k, v in after.items() if k in before} == before
            assert all(v == (False, None, False) for k, v in after.items() if k not in before)
    assert snapshot(run.stopped.domain) == snapshot(run.plain.domain)


def test_the_safe_motion_raises_the_tool_then_goes_home():
    domain = session("instant").domain
    chain, o = domain.planner.chain, domain.options.execution
    part = domain.scene.parts[0]
    from empc_assembly.motions import pick_motion

    approach, waypoints = pick_motion(domain.scene, o, part, part.xy, part.yaw)
    plan = domain.planner.plan(approach, waypoints, "pick")
    act = dict(plan.segments)["act"]
    q = act.positions[act.times.size // 2]  # down at the part
    step = TaskStep(1, "pick", part.name, {"part": part.name, "key": f"0:{part.name}", "round": 0})
    safe = domain.safe_motion(Attempt(step, 0), MotionOutcome("stopped", positions=tuple(q)))
    assert [p for p, _ in safe.segments] == ["retreat", "home"]
    retreat = dict(safe.segments)["retreat"]
    start, end = (chain.fk(retreat.positions[i], o.tool_frame)[:3, 3] for i in (0, -1))
    assert np.allclose(end - start, [0.0, 0.0, o.approach_height_m], atol=1e-3)  # straight up
    assert np.allclose(safe.at(safe.duration)[1], domain.planner.home, atol=1e-9)
