"""The test kit's own helpers that the domain and policy tests lean on: a session run in a
thread (``SessionThread``) and a decision state with stated defaults (``decision_state``)."""

from __future__ import annotations

import math
import threading

import numpy as np

from empc_core.config import parse_run_config
from empc_core.domain import InteractionType, QuerySet
from empc_core.errors import RunStopped
from empc_core.runner import build_session
from empc_core.testing import SessionThread, decision_state


class Held:
    """Stands in for a session: ``run`` holds until its control is closed, then ends as a
    session does (``RunStopped``), or raises ``fails`` at once."""

    def __init__(self, fails: BaseException | None = None):
        self.control = self
        self.closed = threading.Event()
        self.fails = fails

    def close(self):
        self.closed.set()

    def run(self, *args):
        if self.fails is not None:
            raise self.fails
        self.closed.wait(10)
        raise RunStopped("closed")


def test_a_session_thread_keeps_the_result_of_a_run_that_ends_by_itself():
    def session():
        return build_session(parse_run_config({"domain": {"name": "feeding"}, "task": {"steps": 3}}))

    run = SessionThread(session(), 5).start()  # run(5): seed 5
    assert run.join(60) and run.error is None
    assert [s.t for s in run.result.steps] == [1, 2, 3]
    assert run.result.steps == session().run(5).steps


def test_a_held_run_ends_quietly_when_its_control_closes_and_an_error_is_kept():
    held = SessionThread(Held()).start()
    assert not held.join(0.2)  # still held
    assert held.end(10) and held.error is None and held.result is None
    broken = SessionThread(Held(ValueError("domain broke"))).start()
    assert broken.join(10) and isinstance(broken.error, ValueError) and str(broken.error) == "domain broke"


def test_a_decision_state_takes_its_length_from_the_skills_and_fields_over_the_defaults():
    queries = QuerySet([InteractionType("chat", 1.0, 1.0, 0.5)])
    state = decision_state(queries, ["a", "b", "a"])
    assert (state.t, state.T, state.attempt, state.confidence) == (1, 3, 0, 1.0)
    assert list(state.predicted_confidence) == [None, None] and state.step_decay == math.exp(-0.5)
    assert (state.g_des, state.tau_w, state.tau_c, state.tau_r) == (0.5, 0.5, 0.5, 2)
    assert state.engagement.g_tk == 0.1 and not state.history.any() and state.history.shape == (10, 2)
    np.testing.assert_array_equal(state.workload.kernel, np.full((10, 2), 0.025))
    assert decision_state(queries, ["a"] * 4, g_des=0.2, attempt=1).g_des == 0.2
