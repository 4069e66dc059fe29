"""Property test: every generated study file is accepted or refused with a ConfigError that
names the file; nothing else escapes."""

from __future__ import annotations

import copy

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from empc_core.config import read_yaml
from empc_core.errors import ConfigError
from empc_core.study.schema import parse_study

from .test_protocol import SHORT

BASE = read_yaml(SHORT)
scalars = st.one_of(st.none(), st.booleans(), st.integers(-1000, 1000), st.floats(allow_nan=True),
                    st.text(max_size=10))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=3),
                                                       st.dictionaries(st.text(max_size=6), inner, max_size=3)),
                      max_leaves=8)
PATHS = [("name",), ("conditions",), ("conditions", 0, "name"), ("conditions", 1, "policy"), ("between",),
         ("between", "key"), ("between", "levels"), ("counterbalance",), ("calibration",),
         ("calibration", 0, "maps_to"), ("calibration", 1, "step"), ("calibration", 0, "kind"),
         ("questionnaires", "after_condition"), ("questionnaires", "after_study"), ("simulated", "g_des"),
         ("simulated", "impacts"), ("run", "task", "steps"), ("run", "policy"), ("bogus",)]


def _set(data, path, value):
    node = data
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value


@pytest.mark.slow
@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.sampled_from(PATHS), values), min_size=1, max_size=3))
def test_every_study_file_is_accepted_or_refused_clearly(changes):
    data = copy.deepcopy(BASE)
    for path, value in changes:
        try:
            _set(data, path, value)
        except (KeyError, IndexError, TypeError):
            pass  # an earlier change removed the parent: the file is just different
    try:
        parse_study(data, "s.yaml")
    except ConfigError as exc:
        assert str(exc).startswith("s.yaml")
