"""Run-config validation and the plugin registry: every error names the file, the key path, the
value and what is allowed."""

import textwrap
from types import SimpleNamespace

import numpy as np
import pytest

from empc_core.config import load_run_config, parse_run_config, read_yaml
from empc_core.errors import ConfigError, RegistryError
from empc_core.hookspecs import hookimpl
from empc_core.plugins import Registry, _load, get_registry
from empc_core.runner import build_session

POLICIES = [
    "always_query", "empc", "never_query", "no_engagement_track", "no_fake_queries",
    "no_workload_cst", "periodic", "random", "task_confidence_aware", "transparent_empc", "workload_aware",
]


@pytest.fixture
def write(tmp_path):
    def _write(text: str, name: str = "run.yaml"):
        path = tmp_path / name
        path.write_text(textwrap.dedent(text), encoding="utf-8")
        return path

    return _write


def error_of(path) -> str:
    """The message of the ConfigError that loading and building ``path`` raises."""
    with pytest.raises(ConfigError) as exc:
        build_session(load_run_config(path), str(path))
    return str(exc.value)


def test_a_valid_file_is_merged_over_the_defaults(write):
    path = write("""
        domain: {name: feeding}
        user: {g_des: 0.8}
        task: {steps: 4}
    """)
    cfg = load_run_config(path)
    assert cfg.user.g_des == 0.8 and cfg.user.tau_w == 0.5
    assert cfg.task.steps == 4 and cfg.task.max_retries == 2 and cfg.task.tau_c == 0.5
    assert cfg.engagement.lambda_g == pytest.approx(1 / 60) and cfg.engagement.seconds_per_step == 30.0
    np.testing.assert_array_equal(cfg.workload.kernel(), np.full((10, 2), 0.025))
    assert cfg.policy.name == "empc" and cfg.responder.name == "simulated_user"
    assert len(build_session(cfg, str(path)).run().steps) == 4


# ---------------------------------------------------------------- unknown keys


def test_unknown_top_level_key(write):
    path = write("""
        domain: {name: feeding}
        usr: {g_des: 0.5}
    """)
    msg = error_of(path)
    assert str(path) in msg
    assert "usr: unknown key 'usr'" in msg
    assert ("allowed keys: domain, driver, engagement, estimator, observers, perception, policy, responder, safety, seed, "
            "task, user, workload") in msg


def test_unknown_nested_key(write):
    path = write("""
        domain: {name: feeding}
        task: {stepz: 3}
    """)
    msg = error_of(path)
    assert f"{path}: task.stepz: unknown key 'stepz'; allowed keys: max_retries, steps, tau_c" in msg


def test_unknown_key_inside_a_list(write):
    path = write("""
        domain: {name: feeding}
        user:
          g_des_schedule: [{step: 2, g_dez: 0.1}]
    """)
    msg = error_of(path)
    assert "user.g_des_schedule.0.g_dez: unknown key 'g_dez'; allowed keys: g_des, step" in msg


def test_unknown_domain_option(write):
    path = write("""
        domain: {name: feeding, options: {p_sucess: 0.5}}
    """)
    msg = error_of(path)
    assert str(path) in msg
    assert "domain.options.p_sucess: unknown key 'p_sucess'" in msg
    assert "p_success" in msg.split("allowed keys:")[1]


def test_unknown_policy_option(write):
    path = write("""
        domain: {name: feeding}
        policy: {name: empc, options: {horizon: 5, bogus: 1}}
    """)
    msg = error_of(path)
    assert "policy.options.bogus: unknown key 'bogus'; allowed keys: " in msg
    assert "horizon" in msg and "lambda_w" in msg


# ---------------------------------------------------------------- bad values


def test_g_des_out_of_range(write):
    path = write("""
        domain: {name: feeding}
        user: {g_des: 1.5}
    """)
    msg = error_of(path)
    assert msg.startswith(f"{path}: user.g_des:")
    assert "less than or equal to 1" in msg
    assert "1.5" in msg


@pytest.mark.parametrize(
    "yaml_text, where, what",
    [
        ("task: {steps: 0}", "task.steps", "greater than or equal to 1"),
        ("task: {steps: abc}", "task.steps", "valid integer"),
        ("task: {tau_c: -0.1}", "task.tau_c", "greater than or equal to 0"),
        ("engagement: {lambda_g: 0}", "engagement.lambda_g", "greater than 0"),
        ("engagement: {g0: 2}", "engagement.g0", "less than or equal to 1"),
        ("user: {tau_w: 1.2}", "user.tau_w", "less than or equal to 1"),
        ("user: {g_des_schedule: [{step: 0, g_des: 0.3}]}", "user.g_des_schedule.0.step", "greater than or equal to 1"),
        ("seed: -1", "seed", "greater than or equal to 0"),
        ("user: {impacts: {shape_mcq: 1.3}}", "user.impacts", "must lie in [0, 1], got 1.3"),
        # seeds of numpy's generators are whole numbers >= 0; a range of engagement lies in [0, 1], lo <= hi
        ("responder: {name: simulated_user, options: {seed: -1}}", "responder.options.seed",
         "greater than or equal to 0 (got -1)"),
        ("estimator: {name: particle, options: {seed: -2}}", "estimator.options.seed", "greater than or equal to 0"),
        ("responder: {name: simulated_user, options: {true_user: {g0_range: [0.5, 0.1]}}}",
         "responder.options.true_user.g0_range",
         "must be [lo, hi] with 0 <= lo <= hi <= 1 (an engagement range) (got [0.5, 0.1])"),
        ("responder: {name: simulated_user, options: {true_user: {g0_range: [-1, 3]}}}",
         "responder.options.true_user.g0_range", "(an engagement range) (got [-1, 3])"),
    ],
)
def test_bad_values_name_the_key_path(write, yaml_text, where, what):
    path = write("domain: {name: feeding}\n" + yaml_text + "\n")
    msg = error_of(path)
    assert f"{path}: {where}:" in msg
    assert what in msg


@pytest.mark.parametrize(
    "options, where, what, value",
    [
        ("{horizon: 0}", "policy.options.horizon", "greater than or equal to 1", "(got 0)"),
        ("{horizon: 13}", "policy.options.horizon", "less than or equal to 12", "(got 13)"),
        ("{lambda_w: -1}", "policy.options.lambda_w", "greater than or equal to 0", "(got -1)"),
    ],
)
def test_bad_policy_options(write, options, where, what, value):
    path = write(f"""
        domain: {{name: feeding}}
        policy: {{name: empc, options: {options}}}
    """)
    msg = error_of(path)
    assert f"{path}: {where}: " in msg
    assert what in msg and value in msg


def test_bad_workload_aware_option(write):
    path = write("""
        domain: {name: feeding}
        policy: {name: workload_aware, options: {gamma_scale: -1}}
    """)
    assert "policy.options.gamma_scale: Input should be greater than or equal to 0" in error_of(path)


def test_unknown_impact_names_the_domain_query_types(write):
    path = write("""
        domain: {name: feeding}
        user: {impacts: {nope: 0.3}}
    """)
    msg = error_of(path)
    assert f"{path}: user.impacts: unknown query types ['nope']" in msg
    assert "shape_mcq" in msg and "draw_points" in msg


@pytest.mark.parametrize("weights", ["[0.1, 0.2]", "[[0.1, 0.1], [0.2, 0.2]]", "[[0.1, 0.1, 0.1], [0.1, 0.1, 0.1], [0.1, 0.1, 0.1]]"])
def test_workload_weights_of_the_wrong_length(write, weights):
    path = write(f"""
        domain: {{name: feeding}}
        workload: {{horizon: 3, weights: {weights}}}
    """)
    msg = error_of(path)
    assert str(path) in msg
    assert "weights must be one number, 3 numbers or 3 pairs (horizon = 3)" in msg


def test_workload_weights_error_names_the_weights_key(write):
    path = write("""
        domain: {name: feeding}
        workload: {horizon: 3, weights: [0.1, 0.2]}
    """)
    assert f"{path}: workload.weights:" in error_of(path)


def test_workload_weights_forms():
    def kernel(**w):
        return parse_run_config({"domain": {"name": "feeding"}, "workload": {"horizon": 3, **w}}).workload.kernel()

    np.testing.assert_array_equal(kernel(weights=0.1), np.full((3, 2), 0.1))
    np.testing.assert_array_equal(kernel(weights=[0.3, 0.2, 0.1]), [[0.3, 0.3], [0.2, 0.2], [0.1, 0.1]])
    np.testing.assert_array_equal(kernel(weights=[[0.3, 0.0], [0.2, 0.1], [0.1, 0.0]]), [[0.3, 0.0], [0.2, 0.1], [0.1, 0.0]])
    with pytest.raises(ConfigError, match="weights must be ≥ 0"):
        kernel(weights=[0.1, -0.1, 0.1])


# ---------------------------------------------------------------- unknown components


def test_unknown_domain_lists_the_registered_ones(write):
    path = write("domain: {name: cooking}\n")
    msg = error_of(path)
    from empc_core.plugins import get_registry

    registered = ", ".join(get_registry().names("domain"))
    assert "feeding" in registered and "yaml" in registered
    assert msg == f"{path}: domain.name: unknown domain 'cooking'; registered domains: {registered}"


def test_unknown_policy_lists_the_registered_ones(write):
    path = write("""
        domain: {name: feeding}
        policy: {name: mpc}
    """)
    msg = error_of(path)
    assert msg.startswith(f"{path}: policy.name: unknown policy 'mpc'; ")
    assert ", ".join(POLICIES) in msg


def test_unknown_policy_message_spells_policies(write):
    path = write("""
        domain: {name: feeding}
        policy: {name: mpc}
    """)
    assert "registered policies: " in error_of(path)


def test_unknown_responder_and_observer(write):
    msg = error_of(write("domain: {name: feeding}\nresponder: {name: telepathy}\n"))
    assert "responder.name: unknown responder 'telepathy'; registered responders: simulated_user, tablet, terminal" in msg
    msg = error_of(write("domain: {name: feeding}\nobservers: [{name: csv}]\n"))
    assert "observers[0].name: unknown observer 'csv'; registered observers: jsonl, monitor, table" in msg


# ---------------------------------------------------------------- the file itself


def test_invalid_yaml_syntax(write):
    path = write("domain: {name: feeding\n")
    with pytest.raises(ConfigError) as exc:
        load_run_config(path)
    msg = str(exc.value)
    assert msg.startswith(f"{path}: invalid YAML:")
    assert "line" in msg


@pytest.mark.parametrize("text, kind", [("- a\n- b\n", "list"), ("just text\n", "str"), ("42\n", "int")])
def test_top_level_must_be_a_mapping(write, text, kind):
    path = write(text)
    with pytest.raises(ConfigError) as exc:
        load_run_config(path)
    assert str(exc.value) == f"{path}: the top level must be a mapping of keys, got {kind}"


def test_missing_file(tmp_path):
    path = tmp_path / "absent.yaml"
    with pytest.raises(ConfigError, match="cannot read"):
        read_yaml(path)


def test_empty_file_needs_a_domain(write):
    path = write("")
    assert read_yaml(path) == {}
    with pytest.raises(ConfigError) as exc:
        load_run_config(path)
    assert str(exc.value).startswith(f"{path}: domain: Field required")


# ---------------------------------------------------------------- the plugin registry


def factory(options):
    return options


def test_duplicate_registration_names_both_plugins():
    reg = Registry()
    reg.add("policy", "mine", factory, "plugin_a")
    with pytest.raises(RegistryError) as exc:
        reg.add("policy", "mine", factory, "plugin_b")
    assert str(exc.value) == "policy 'mine' is registered twice: by 'plugin_a' and by 'plugin_b'"
    # the same name in another kind is fine
    reg.add("observer", "mine", factory, "plugin_b")
    assert reg.get("policy", "mine").plugin == "plugin_a"


def test_unknown_name_lists_the_registered_ones():
    reg = Registry()
    reg.add("policy", "beta", factory, "p")
    reg.add("policy", "alpha", factory, "p")
    with pytest.raises(RegistryError) as exc:
        reg.get("policy", "gamma")
    assert "unknown policy 'gamma'" in str(exc.value)
    assert "alpha, beta" in str(exc.value)
    assert isinstance(exc.value, KeyError)
    with pytest.raises(RegistryError, match="registered domains: none"):
        reg.get("domain", "feeding")


def test_registry_rejects_bad_entries():
    reg = Registry()
    with pytest.raises(RegistryError, match="unknown registry kind 'widget'"):
        reg.add("widget", "x", factory, "p")
    with pytest.raises(RegistryError, match="invalid name ''"):
        reg.add("policy", "", factory, "p")
    with pytest.raises(RegistryError, match="non-callable factory"):
        reg.add("policy", "x", 3, "p")


def test_process_registry_has_the_built_ins_and_feeding():
    reg = get_registry()
    assert reg.names("policy") == POLICIES
    assert "feeding" in reg.names("domain")
    assert reg.get("policy", "empc").plugin == "empc"
    assert reg.failures == []


class _DuplicatePlugin:
    @hookimpl
    def empc_register_policies(self, register):
        register("my_policy", factory)
        register("empc", factory)  # taken by the built-ins


def _entry_point(name, obj=None, error=None):
    def load():
        if error is not None:
            raise error
        return obj

    return SimpleNamespace(name=name, value=f"{name}_pkg:plugin", dist=None, load=load)


def test_plugin_loading_records_a_duplicate_and_keeps_the_others():
    reg = Registry()
    _load(reg, entry_points=[_entry_point("dup", _DuplicatePlugin()),
                             _entry_point("broken", error=ImportError("no module named broken_pkg"))])
    failures = {p.name: p.error for p in reg.failures}
    assert set(failures) == {"dup", "broken"}
    assert "policy 'empc' is registered twice: by 'empc' and by 'dup'" in failures["dup"]
    assert failures["broken"] == "import failed: ImportError: no module named broken_pkg"
    assert reg.get("policy", "empc").plugin == "empc"  # the built-in is kept
    assert reg.get("policy", "my_policy").plugin == "dup"
    assert "always_query" in reg.names("policy")


def test_a_grid_that_repeats_a_value_is_refused_naming_it(tmp_path):
    from pathlib import Path

    import yaml

    from empc_core.config import distinct
    from empc_core.experiments.simulation import PAPER_SIMULATION, load_simulation_config

    assert distinct([0.2, 0.5, 0.8]) == [0.2, 0.5, 0.8]
    with pytest.raises(ValueError, match=r"^0.5 is given twice; give each value once"):
        distinct([0.2, 0.5, 0.8, 0.5])
    study = yaml.safe_load(Path(PAPER_SIMULATION).read_text())
    study["grid"]["tau_w"] = study["grid"]["tau_w"] + study["grid"]["tau_w"][:1]
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(study))
    with pytest.raises(ConfigError, match=rf"{path}: grid.tau_w: .* is given twice"):
        load_simulation_config(path)


def test_a_table_point_off_the_grid_is_refused_before_the_study_runs(tmp_path):
    from pathlib import Path

    import yaml

    from empc_core.experiments.simulation import PAPER_SIMULATION, load_simulation_config

    for key, field, value in (("table1", "p_success", 0.85), ("table1", "tau_w", 0.55), ("fig3b", "g_des", 0.3)):
        study = yaml.safe_load(Path(PAPER_SIMULATION).read_text())
        study[key][field] = value
        path = tmp_path / "study.yaml"
        path.write_text(yaml.safe_dump(study))
        with pytest.raises(ConfigError, match=rf"{path}: {key}.{field}: {value:g} is not on the grid \(grid.{field}: "):
            load_simulation_config(path)


@pytest.mark.parametrize("policy", ["always_query", "never_query", "task_confidence_aware", "random", "periodic"])
def test_a_policy_without_options_refuses_any_naming_the_key(write, policy):
    path = write(f"""
        domain: {{name: feeding}}
        policy: {{name: {policy}, options: {{period: 0}}}}
    """)
    assert f"{path}: policy.options.period: unknown key 'period'" in error_of(path)
