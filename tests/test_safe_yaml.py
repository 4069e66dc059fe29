"""YAML that people write: refused with the file, the place and what to do, never guessed."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from empc_core.config import load_run_config, read_yaml
from empc_core.errors import ConfigError
from empc_core.safe_yaml import MAX_DEPTH, MAX_NODES, load_yaml_file, load_yaml_text

ROOT = Path(__file__).resolve().parents[1]


def write(tmp_path, text, name="run.yaml") -> Path:
    path = tmp_path / name
    path.write_bytes(text.encode("utf-8") if isinstance(text, str) else text)
    return path


@pytest.mark.parametrize("config", sorted((ROOT / "configs").glob("*.yaml")), ids=lambda p: p.name)
def test_every_shipped_config_reads_as_plain_yaml_does(config):
    assert read_yaml(config) == (yaml.safe_load(config.read_text(encoding="utf-8")) or {})


def test_yes_is_not_a_number_and_not_a_boolean(tmp_path):
    path = write(tmp_path, "user: {g_des: yes}\n")
    assert read_yaml(path) == {"user": {"g_des": "yes"}}
    with pytest.raises(ConfigError, match=r"run.yaml: user.g_des: Input should be a valid number.*got 'yes'"):
        load_run_config(path)
    assert load_yaml_text("a: true\nb: False\nc: on\n", "x") == {"a": True, "b": False, "c": "on"}


def test_a_key_given_twice_is_refused_with_both_lines(tmp_path):
    path = write(tmp_path, "seed: 1\nuser:\n  g_des: 0.2\n  g_des: 0.8\n")
    with pytest.raises(ConfigError, match=r"run.yaml: line 4: key 'user.g_des' is given twice \(first on line 3\)"):
        read_yaml(path)
    with pytest.raises(ConfigError, match=r"line 2: key 'seed' is given twice"):
        load_yaml_text("seed: 1\nseed: 2\n", "x")
    assert load_yaml_text("- {a: 1}\n- {a: 2}\n", "x") == [{"a": 1}, {"a": 2}]  # the same key in two mappings


def test_an_alias_bomb_is_refused_before_it_is_built(tmp_path):
    lines = ['a0: &a0 ["x", "x", "x", "x", "x", "x", "x", "x", "x", "x"]']
    for i in range(1, 10):
        lines.append(f"a{i}: &a{i} [{', '.join(['*a%d' % (i - 1)] * 10)}]")
    path = write(tmp_path, "\n".join(lines) + "\n")  # 10^10 strings once expanded
    start = time.process_time()
    with pytest.raises(ConfigError, match=f"more than {MAX_NODES} values once its aliases are expanded"):
        read_yaml(path)
    assert time.process_time() - start < 5  # CPU seconds: it never expanded them
    assert load_yaml_text("a: &x [1, 2]\nb: *x\n", "x") == {"a": [1, 2], "b": [1, 2]}  # an honest alias


@pytest.mark.slow
def test_deep_nesting_is_refused(tmp_path):
    with pytest.raises(ConfigError, match=f"nested more than {MAX_DEPTH} levels deep"):
        read_yaml(write(tmp_path, "a: " + "[" * 200 + "]" * 200 + "\n"))
    with pytest.raises(ConfigError, match="run.yaml: nested"):
        read_yaml(write(tmp_path, "a: " + "[" * 100_000 + "\n"))


@pytest.mark.parametrize("value, shown", [(".nan", "nan"), (".inf", "inf"), ("-.inf", "-inf")])
def test_numbers_that_are_not_finite_are_refused_with_their_path(tmp_path, value, shown):
    path = write(tmp_path, f"workload:\n  weights: [0.1, {value}]\n")
    with pytest.raises(ConfigError, match=rf"run.yaml: workload.weights\[1\]: {shown} is not a finite number"):
        read_yaml(path)


def test_bytes_that_are_not_utf8_are_refused_with_their_line(tmp_path):
    path = write(tmp_path, b"seed: 1\nuser: {g_des: 0.5}  # caf\xe9\n")
    with pytest.raises(ConfigError, match=r"run.yaml: line 2: not UTF-8 text \(byte 33: 0xe9\); save the file as UTF-8"):
        read_yaml(path)


def test_a_file_past_the_size_limit_a_directory_and_a_missing_file(tmp_path):
    path = write(tmp_path, "seed: 1\n" + "# padding\n" * 200)
    with pytest.raises(ConfigError, match=r"run.yaml: \d+ bytes is larger than the 100 bytes a YAML input may have"):
        load_yaml_file(path, max_bytes=100)
    with pytest.raises(ConfigError, match="is a directory; give a YAML file"):
        read_yaml(tmp_path)
    with pytest.raises(ConfigError, match="missing.yaml: cannot read: No such file or directory"):
        read_yaml(tmp_path / "missing.yaml")


@pytest.mark.subprocess
@pytest.mark.parametrize("text, message", [
    ("user:\n  g_des: 0.2\n  g_des: 0.8\n", "is given twice"),
    ("seed: .nan\n", "is not a finite number"),
    ("user: {g_des: yes}\n", "user.g_des: Input should be a valid number"),
    ("a: [1, 2\n", "invalid YAML"),
])
def test_empc_run_refuses_them_with_exit_2_and_no_traceback(tmp_path, text, message):
    path = write(tmp_path, text)
    out = subprocess.run([sys.executable, "-m", "empc_core.cli", "run", str(path)], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and message in out.stderr and "Traceback" not in out.stderr, out.stderr


@pytest.mark.parametrize("schedule, message", [
    ([{"step": 11, "g_des": 0.2}], "user.g_des_schedule: step 11 is past the task's last step (task.steps = 10)"),
    ([{"step": 3, "g_des": 0.2}, {"step": 3, "g_des": 0.4}], "user.g_des_schedule: step 3 is given twice"),
])
def test_a_schedule_step_past_the_task_or_given_twice_is_refused(tmp_path, schedule, message):
    path = write(tmp_path, yaml.safe_dump({"domain": {"name": "feeding"}, "user": {"g_des_schedule": schedule}}))
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")):
        load_run_config(path)


def test_a_plan_state_with_nan_or_too_many_sequences_is_refused():
    import json

    from empc_core.planning import plan_from_json

    state = json.loads((ROOT / "docs" / "examples" / "plan_state.json").read_text(encoding="utf-8"))
    assert plan_from_json(json.dumps(state), "state.json")["query"] in (None, "shape_mcq", "draw_points")
    text = json.dumps(state).replace('"confidence": ' + json.dumps(state["confidence"]), '"confidence": NaN')
    with pytest.raises(ConfigError, match="state.json: NaN is not a finite number"):
        plan_from_json(text, "state.json")
    many = dict(state, queries=[{"name": f"q{i}", "q_d": 1, "q_rd": 1, "impact": 0.5} for i in range(40)],
                skills=["skewer"] * 12, policy={"name": "empc", "options": {"horizon": 12}})
    start = time.process_time()
    with pytest.raises(ConfigError, match=r"40 query types and no query over a horizon of 12 steps make 41\^12"):
        plan_from_json(json.dumps(many), "state.json")
    assert time.process_time() - start < 5
    with pytest.raises(ConfigError, match="nested too deeply"):
        plan_from_json("[" * 100_000, "state.json")
    # what JSON or a lax reading would take without a word: a key twice, a number as text or a flag, an attempt the
    # step has not, a predicted confidence out of range or not one per later step, a query without a name
    text = json.dumps(state)
    for bad, message in (
            (text[:-1] + ', "g_des": 0.2}', "state.json: the key 'g_des' is given twice in one object; give it once"),
            (json.dumps({**state, "attempt": "0"}), "state.json: attempt: Input should be a valid integer (got '0')"),
            (json.dumps({**state, "attempt": True}), "state.json: attempt: Input should be a valid integer (got True)"),
            (json.dumps({**state, "attempt": 3}), "state.json: attempt: 3 is more than task.max_retries (2)"),
            (json.dumps({**state, "predicted_confidence": [2.0, 0.5, 0.5, 0.5, 0.5]}),
             "state.json: predicted_confidence.0: Input should be less than or equal to 1 (got 2.0)"),
            (json.dumps({**state, "predicted_confidence": [0.5]}),
             "state.json: predicted_confidence: 1 value(s) for 5 later step(s)"),
            (json.dumps({**state, "queries": [{**state["queries"][0], "name": ""}, state["queries"][1]]}),
             "state.json: queries.0.name: String should have at least 1 character")):
        with pytest.raises(ConfigError) as caught:
            plan_from_json(bad, "state.json")
        assert str(caught.value).startswith(message), (message, str(caught.value))
    assert plan_from_json(json.dumps({**state, "predicted_confidence": [0.5, None, 0.7, 1, 0.2]}), "state.json")
