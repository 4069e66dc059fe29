"""MPCProblem's validation at its boundaries, its messages, and the arrays it keeps."""

import math

import numpy as np
import pytest

from empc_core.control import MPCProblem, branch_and_bound, enumerate_solve
from empc_core.errors import ConfigError

A = math.exp(-0.5)


def kwargs(**kw) -> dict:
    base = dict(loads=np.array([[0.0, 0.0], [1.0, 1.0]]), impacts=np.array([0.0, 0.5]),
                allowed=np.ones((2, 2), dtype=bool), g_tk=0.1, age=1, step_decay=A,
                kernel=np.full((3, 2), 0.025), bias=0.0, history=np.zeros((3, 2)), g_des=0.5, tau_w=0.5)
    return base | kw


@pytest.mark.parametrize("kw", [
    dict(loads=np.zeros((1, 2)), impacts=np.zeros(1), allowed=np.ones((2, 1), dtype=bool)),  # only "no query"
    dict(kernel=np.zeros((3, 2))),   # weights may be 0
    dict(g_tk=1.0), dict(g_tk=0.0), dict(g_des=1.0), dict(g_des=0.0),
    dict(step_decay=1.0),            # no decay at all
    dict(age=0),
])
def test_boundary_values_are_accepted(kw):
    p = MPCProblem(**kwargs(**kw))
    assert enumerate_solve(p).cost == pytest.approx(branch_and_bound(p).cost)


@pytest.mark.parametrize("kw, message", [
    (dict(loads=np.array([[0.0, 0.0], [-1.0, 1.0]])), "loads q_d, q_rd must be ≥ 0"),
    (dict(kernel=np.full((3, 3), 0.025), history=np.zeros((3, 3))), "kernel must have shape (H, 2) with weights ≥ 0"),
    (dict(g_des=1.5), "g_tk and g_des must lie in [0, 1], got 0.1, 1.5"),
    (dict(age=-1), "age must be ≥ 0 and step_decay in (0, 1]"),
    (dict(lambda_w=-1.0), "cost weights must be ≥ 0, got w_engagement=1.0, lambda_w=-1.0"),
])
def test_refusals_say_exactly_what_is_wrong(kw, message):
    with pytest.raises(ConfigError) as err:
        MPCProblem(**kwargs(**kw))
    assert str(err.value) == message


def test_inputs_given_as_lists_become_read_only_arrays_of_the_right_type():
    p = MPCProblem(**kwargs(loads=[[0, 0], [1, 1]], impacts=[0, 0.5], allowed=[[1, 1], [1, 0]],
                            kernel=[[0.025, 0.025]] * 3, history=[[0, 0]] * 3))
    for name, dtype in (("loads", float), ("impacts", float), ("allowed", bool), ("kernel", float), ("history", float)):
        value = getattr(p, name)
        assert isinstance(value, np.ndarray) and value.dtype == dtype, name
        with pytest.raises(ValueError):
            value.flat[0] = 1
    # the 0/1 allowed matrix means what the boolean one does
    q = MPCProblem(**kwargs(allowed=np.array([[True, True], [True, False]])))
    assert enumerate_solve(p).sequence == enumerate_solve(q).sequence == branch_and_bound(p).sequence
