"""Property tests: every generated run config, plan state and YAML text is either accepted or
refused with a ConfigError (which names the file); nothing else escapes."""

from __future__ import annotations

import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from empc_core.config import RunConfig, parse_run_config
from empc_core.errors import ConfigError
from empc_core.planning import plan_from_json
from empc_core.safe_yaml import load_yaml_text

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(st.text(max_size=8), inner, max_size=4)),
                      max_leaves=12)

KEYS = {
    "domain": st.fixed_dictionaries({"name": st.sampled_from(["feeding", "yaml", "nope", ""])},
                                    optional={"options": st.dictionaries(st.sampled_from(
                                        ["p_success", "model", "plate", "tpr", "bogus"]), values, max_size=3)}),
    "policy": st.fixed_dictionaries({"name": st.sampled_from(["empc", "random", "periodic", "x"])},
                                    optional={"options": st.dictionaries(st.sampled_from(
                                        ["horizon", "lambda_w", "bogus"]), values, max_size=2)}),
    "task": st.dictionaries(st.sampled_from(["steps", "max_retries", "tau_c", "extra"]), values, max_size=3),
    "user": st.dictionaries(st.sampled_from(["g_des", "tau_w", "impacts", "g_des_schedule",
                                             "schedule_overrides_user"]), values, max_size=3),
    "engagement": st.dictionaries(st.sampled_from(["lambda_g", "seconds_per_step", "g0"]), values, max_size=2),
    "workload": st.dictionaries(st.sampled_from(["horizon", "weights", "bias"]), values, max_size=2),
    "seed": values,
    "unknown_key": values,
}
configs = st.dictionaries(st.sampled_from(sorted(KEYS)), st.none(), max_size=6).flatmap(
    lambda picked: st.fixed_dictionaries({k: KEYS[k] for k in picked}))


@pytest.mark.slow
@SETTINGS
@given(configs)
def test_a_run_config_validates_or_is_refused_clearly(data):
    try:
        cfg = parse_run_config(data, "gen.yaml")
    except ConfigError as exc:
        assert str(exc).startswith("gen.yaml: ")
    else:
        assert isinstance(cfg, RunConfig)


plan_keys = st.dictionaries(
    st.sampled_from(["queries", "skills", "attempt", "confidence", "predicted_confidence", "g_des", "tau_w",
                     "engagement", "history", "task", "policy", "bogus"]), values, max_size=6)


@pytest.mark.slow
@SETTINGS
@given(plan_keys)
def test_a_plan_state_decides_or_is_refused_clearly(state):
    try:
        text = json.dumps(state)
    except ValueError:
        return
    try:
        out = plan_from_json(text, "state.json")
    except ConfigError as exc:
        assert str(exc).startswith("state.json")
    else:
        assert "query" in out


@SETTINGS
@given(st.text(max_size=200))
def test_any_text_reads_as_yaml_or_is_refused_clearly(text):
    try:
        load_yaml_text(text, "gen.yaml")
    except ConfigError as exc:
        assert str(exc).startswith("gen.yaml")


@pytest.mark.parametrize("text", ["a: !!python/object:os.system x\n", "? [1, 2]\n: 3\n", "a: *nowhere\n"])
def test_tags_complex_keys_and_unknown_aliases_are_refused(text):
    with pytest.raises(ConfigError, match="gen.yaml"):
        load_yaml_text(text, "gen.yaml")
