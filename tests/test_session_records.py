"""What a session hands back and accepts, beyond tests/test_session.py: the per-step arrays and
the bounds of a requested g_des."""

import numpy as np
import pytest

from empc_core.config import parse_run_config
from empc_core.runner import build_session


def session(**over):
    return build_session(parse_run_config({"domain": {"name": "yaml", "options": {
        "skills": {"a": ""}, "queries": {"help": {"q_d": 2, "q_rd": 2, "impact": 1.0, "assists": ["a"],
                                                   "form": "points"}},
        "confidence": {"model": "oracle"}, "p_success": 0.5, "p_assisted": 1.0, "plan": ["a"]}},
        "policy": {"name": "always_query"}, "task": {"steps": 5}, **over}))


def test_arrays_are_the_step_records_column_by_column():
    result = session().run(1)
    arrays = result.arrays()
    assert set(arrays) == {"engagement", "workload", "g_des", "tau_w", "success"}
    for key in ("engagement", "workload", "g_des", "tau_w", "success"):
        np.testing.assert_array_equal(arrays[key], [getattr(s, key) for s in result.steps])
    assert arrays["success"].dtype == bool
    # always asking the hard query: w_t = 0.1·t
    np.testing.assert_allclose(arrays["workload"], [0.1, 0.2, 0.3, 0.4, 0.5])


@pytest.mark.parametrize("g_des", [0.0, 1.0])
def test_request_g_des_accepts_both_ends(g_des):
    s = session()
    s.request_g_des(g_des)
    assert [r.g_des for r in s.run(0).steps] == [g_des] * 5
