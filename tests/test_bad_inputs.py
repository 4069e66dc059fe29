"""A battery of bad inputs across every command: each is refused with exit code 2 and a message
that names the file (or option), the key and what is allowed, never with a traceback, a hang or
a memory blow-up (every case runs in-process in well under a second)."""

from __future__ import annotations

import io
import json
import sys
from pathlib import Path

import pytest

from empc_core import cli

ROOT = Path(__file__).resolve().parents[1]

# (YAML of a run config, a fragment the message must contain)
RUN_CONFIGS = [
    ("domain: {name: feeding\n", "invalid YAML"),
    ("domain: [1, 2\n", "invalid YAML"),
    ("- a\n- b\n", "the top level must be a mapping"),
    ("seed: 1\nseed: 2\ndomain: {name: feeding}\n", "key 'seed' is given twice"),
    ("domain: {name: feeding}\nuser: {g_des: .nan}\n", "user.g_des: nan is not a finite number"),
    ("domain: {name: feeding}\nuser: {tau_w: .inf}\n", "user.tau_w: inf is not a finite number"),
    ("domain: {name: feeding}\nuser: {g_des: yes}\n", "user.g_des: Input should be a valid number"),
    ("domain: {name: feeding}\nuser: {g_des: 1.5}\n", "user.g_des: Input should be less than or equal to 1"),
    ("domain: {name: feeding}\nuser: {g_des: -0.1}\n", "user.g_des: Input should be greater than or equal to 0"),
    ("domain: {name: feeding}\nuser: {tau_w: 2}\n", "user.tau_w: Input should be less than or equal to 1"),
    ("domain: {name: feeding}\nuser: {impacts: {draw_points: 1.5}}\n", "impact of 'draw_points' must lie in [0, 1]"),
    ("domain: {name: feeding}\nuser: {impacts: {nope: 0.5}}\n", "user.impacts: unknown query types ['nope']"),
    ("domain: {name: feeding}\nuser: {g_des_schedule: [{step: 0, g_des: 0.2}]}\n", "greater than or equal to 1"),
    ("domain: {name: feeding}\nuser: {g_des_schedule: [{step: 11, g_des: 0.2}]}\n", "past the task's last step"),
    ("domain: {name: feeding}\nuser: {g_des_schedule: [{step: 2, g_des: 0.2}, {step: 2, g_des: 0.3}]}\n",
     "step 2 is given twice"),
    ("domain: {name: feeding}\nuser: {g_des_schedule: [{step: 2, g_des: 7}]}\n", "less than or equal to 1"),
    ("domain: {name: feeding}\nuser: {colour: blue}\n", "unknown key 'colour'; allowed keys: g_des, g_des_schedule"),
    ("domain: {name: feeding}\ntask: {steps: 0}\n", "task.steps: Input should be greater than or equal to 1"),
    ("domain: {name: feeding}\ntask: {steps: 100000}\n", "task.steps: Input should be less than or equal to 10000"),
    ("domain: {name: feeding}\ntask: {steps: ten}\n", "task.steps: Input should be a valid integer"),
    ("domain: {name: feeding}\ntask: {max_retries: -1}\n", "task.max_retries: Input should be greater than"),
    ("domain: {name: feeding}\ntask: {tau_c: 1.5}\n", "task.tau_c: Input should be less than or equal to 1"),
    ("domain: {name: feeding}\ntask: {extra: 1}\n", "unknown key 'extra'; allowed keys: max_retries, steps, tau_c"),
    ("domain: {name: feeding}\nengagement: {lambda_g: 0}\n", "engagement.lambda_g: Input should be greater than 0"),
    ("domain: {name: feeding}\nengagement: {seconds_per_step: -30}\n", "engagement.seconds_per_step"),
    ("domain: {name: feeding}\nengagement: {g0: 3}\n", "engagement.g0: Input should be less than or equal to 1"),
    ("domain: {name: feeding}\nworkload: {horizon: 0}\n", "workload.horizon: Input should be greater than"),
    ("domain: {name: feeding}\nworkload: {horizon: 5000}\n", "workload.horizon: Input should be less than"),
    ("domain: {name: feeding}\nworkload: {weights: [0.1, 0.2]}\n", "weights must be one number, 10 numbers or 10 pairs"),
    ("domain: {name: feeding}\nworkload: {weights: -0.1}\n", "weights must be ≥ 0"),
    ("domain: {name: feeding}\nworkload: {bias: .nan}\n", "workload.bias: nan is not a finite number"),
    ("domain: {name: feeding}\nseed: -1\n", "seed: Input should be greater than or equal to 0"),
    ("domain: {name: feeding}\nseed: 1.5\n", "seed: Input should be a valid integer"),
    ("domain: {name: nowhere}\n", "domain.name: unknown domain 'nowhere'; registered domains:"),
    ("domain: {name: feeding}\npolicy: {name: clever}\n", "policy.name: unknown policy 'clever'; registered policies:"),
    ("domain: {name: feeding}\nresponder: {name: oracle}\n", "responder.name: unknown responder 'oracle'"),
    ("domain: {name: feeding}\nobservers: [{name: printer}]\n", "observers[0].name: unknown observer 'printer'"),
    ("domain: {name: feeding}\npolicy: {name: empc, options: {horizon: 0}}\n", "policy.options.horizon"),
    ("domain: {name: feeding}\npolicy: {name: empc, options: {horizon: 50}}\n", "policy.options.horizon"),
    ("domain: {name: feeding}\npolicy: {name: empc, options: {speed: 1}}\n", "policy.options.speed: unknown key"),
    ("domain: {name: feeding, options: {p_success: 2}}\n", "domain.options.p_success"),
    ("domain: {name: feeding, options: {model: quantum}}\n", "domain.options.model"),
    ("domain: {name: feeding, options: {plate: moon_rocks, model: embodied}}\n", "domain.options.plate"),
    ("domain: {name: feeding, options: {wings: 2}}\n", "domain.options.wings: unknown key"),
    ("domain: {name: feeding}\nresponder: {name: simulated_user, options: {choice_error: 2}}\n",
     "responder.options.choice_error"),
    ("domain: {name: feeding}\nresponder: {name: tablet, options: {port: 70000}}\n", "responder.options.port"),
    ("domain: {name: feeding}\nresponder: {name: tablet, options: {on_timeout: maybe}}\n",
     "responder.options.on_timeout"),
    ("domain: {name: feeding}\nresponder: {name: tablet, options: {lock_ms: -5}}\n", "responder.options.lock_ms"),
    ("domain: {name: feeding}\nobservers: [{name: monitor, options: {rate_hz: 0}}]\n", "observers[0].options.rate_hz"),
    ("domain: {name: feeding}\nobservers: [{name: jsonl, options: {}}]\n", "observers[0].options.path: Field required"),
    ("domain: {name: yaml, options: {skills: {}}}\n", "domain.options"),
    ("user: {g_des: 0.5}\n", "domain: Field required"),
    ("a: &a [1, 2]\nb: *a\nc: *missing\n", "invalid YAML"),
    ("a: " + "[" * 100 + "]" * 100 + "\n", "nested more than 64 levels deep"),
    ("x: !!python/object:os.system ls\n", "invalid YAML"),
]

# (JSON text of a plan state, a fragment the message must contain); "{example}" is the shipped state
EXAMPLE = json.loads((ROOT / "docs" / "examples" / "plan_state.json").read_text(encoding="utf-8"))


def _state(**change):
    state = dict(EXAMPLE)
    for key, value in change.items():
        if value is None:
            state.pop(key, None)
        else:
            state[key] = value
    return json.dumps(state)


PLAN_STATES = [
    ("{", "invalid JSON"),
    ("[1, 2]", "the state must be a JSON object"),
    ("null", "the state must be a JSON object"),
    ('{"confidence": NaN}', "NaN is not a finite number"),
    ('{"confidence": Infinity}', "Infinity is not a finite number"),
    ("[" * 100_000, "nested too deeply"),
    (_state(queries=[]), "queries: List should have at least 1 item"),
    (_state(queries=None), "queries: Field required"),
    (_state(skills=[]), "skills: List should have at least 1 item"),
    (_state(confidence=1.5), "confidence: Input should be less than or equal to 1"),
    (_state(confidence="high"), "confidence: Input should be a valid number"),
    (_state(g_des=-1), "g_des: Input should be greater than or equal to 0"),
    (_state(tau_w=9), "tau_w: Input should be less than or equal to 1"),
    (_state(attempt=-1), "attempt: Input should be greater than or equal to 0"),
    (_state(history=[[1, 2, 3]]), "history[0]: must be [q_d, q_rd]"),
    (_state(history=[[1, -2]]), "history[0]: must be [q_d, q_rd] with values ≥ 0"),
    (_state(history=[[1, 1]] * 11), "history: at most 10 steps"),
    (_state(engagement={"g_tk": 2, "steps_since_query": 0}), "engagement.g_tk"),
    (_state(engagement={"g_tk": 0.3}), "engagement.steps_since_query: Field required"),
    (_state(bogus=1), "unknown key 'bogus'"),
    (_state(policy={"name": "nope"}), "unknown policy 'nope'"),
    (_state(policy={"name": "empc", "options": {"horizon": 0}}), "policy.options.horizon"),
    (_state(queries=[{"name": "q", "q_d": -1, "q_rd": 1, "impact": 0.5}]), "queries.0.q_d"),
    (_state(queries=[{"name": "q", "q_d": 1, "q_rd": 1, "impact": 7}]), "queries.0.impact"),
    (_state(queries=[{"name": "q", "q_d": 1, "q_rd": 1, "impact": 0.5, "form": "essay"}]),
     "queries.0.form"),
    (_state(task={"steps": 10, "max_retries": 2, "tau_c": 3}), "task.tau_c"),
    (_state(queries=[{"name": f"q{i}", "q_d": 1, "q_rd": 1, "impact": 0.5} for i in range(40)],
            skills=["skewer"] * 12, policy={"name": "empc", "options": {"horizon": 12}}),
     "action sequences, more than"),
]


def run_cli(args, stdin: str | None = None, monkeypatch=None):
    err, out = io.StringIO(), io.StringIO()
    old = sys.stdout, sys.stderr, sys.stdin
    sys.stdout, sys.stderr = out, err
    if stdin is not None:
        sys.stdin = io.StringIO(stdin)
    try:
        try:
            code = cli.main([str(a) for a in args])
        except SystemExit as exc:  # argparse
            code = exc.code
    finally:
        sys.stdout, sys.stderr, sys.stdin = old
    return code, out.getvalue(), err.getvalue()


def refused(code, err, *fragments):
    assert code == 2, err
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in err, (fragment, err)


@pytest.mark.parametrize("text, fragment", RUN_CONFIGS, ids=[f"run{i}" for i in range(len(RUN_CONFIGS))])
def test_run_refuses_a_bad_config(tmp_path, text, fragment):
    path = tmp_path / "run.yaml"
    path.write_text(text, encoding="utf-8")
    code, _, err = run_cli(["run", path, "--quiet"])
    refused(code, err, str(path), fragment)


@pytest.mark.parametrize("text, fragment", PLAN_STATES, ids=[f"plan{i}" for i in range(len(PLAN_STATES))])
def test_plan_refuses_a_bad_state_from_a_file_and_from_stdin(tmp_path, text, fragment):
    path = tmp_path / "state.json"
    path.write_text(text, encoding="utf-8")
    code, _, err = run_cli(["plan", path])
    refused(code, err, str(path), fragment)
    code, _, err = run_cli(["plan", "-"], stdin=text)
    refused(code, err, "<stdin>", fragment)


@pytest.mark.parametrize("make, fragment", [
    (lambda d: d / "missing.yaml", "cannot read: No such file or directory"),
    (lambda d: d, "is a directory; give a YAML file"),
    (lambda d: (d / "big.yaml").write_text("# x\n" * 2_000_000) and d / "big.yaml", "bytes a YAML input may have"),
    (lambda d: (d / "latin1.yaml").write_bytes(b"seed: 1 # caf\xe9\n") and d / "latin1.yaml", "not UTF-8 text"),
    (lambda d: (d / "empty.yaml").write_text("") is not None and d / "empty.yaml", "domain: Field required"),
])
def test_run_refuses_a_file_it_cannot_use(tmp_path, make, fragment):
    code, _, err = run_cli(["run", make(tmp_path), "--quiet"])
    refused(code, err, fragment)


@pytest.mark.parametrize("args, fragment", [
    (["plan", "{d}/missing.json"], "cannot read"),
    (["plan", "{d}"], "is a directory"),
    (["replay", "{d}/missing.jsonl"], "cannot read: No such file or directory"),
    (["replay", "{d}"], "is a directory; give a JSON Lines log"),
    (["replay", "{d}/junk.jsonl"], "the log holds no session"),
    (["replay", "{d}/one.jsonl", "--session", "2"], "--session 2: the log holds sessions 1 to 1"),
    (["reproduce", "--out", "{d}/o", "--config", "{d}/missing.yaml"], "cannot read"),
    (["reproduce", "--out", "{d}/o", "--config", "{d}/junk.jsonl"], "the top level must be a mapping"),
    (["reproduce", "--out", "{d}/o", "--config", "{d}/study.yaml"], "unknown key 'wrong'"),
    (["compare", "{d}/missing.yaml", "--out", "{d}/o"], "cannot read"),
    (["compare", "{d}/bad_run.yaml", "--out", "{d}/o"], "user.g_des"),
    (["compare", "{ROOT}/configs/feeding.yaml", "--out", "{d}/o", "--simulation-study", "{d}/study.yaml"], "unknown key 'wrong'"),
    (["run", "{ROOT}/configs/feeding.yaml", "--log", "{d}"], "is a directory; --log takes a file"),
    (["run", "{ROOT}/configs/feeding.yaml", "--port", "9000"], "--host, --monitor-host and --port need --ui"),
    (["run", "{ROOT}/configs/feeding.yaml", "--seed", "-3"], "argument --seed: -3 is not allowed"),
    (["bench", "--instances", "0"], "argument --instances: 0 is not allowed"),
    (["bench", "--seed", "x"], "argument --seed: 'x' is not a whole number"),
    (["reproduce", "--out", "{d}/o", "--workers", "0"], "argument --workers: 0 is not allowed"),
    (["compare", "{ROOT}/configs/feeding.yaml", "--out", "{d}/o", "--tau-w", "-1"], "argument --tau-w: -1 is not allowed"),
    (["replay", "{d}/one.jsonl", "--ui", "--port", "-1"], "argument --port: -1 is not allowed"),
    (["frobnicate"], "invalid choice: 'frobnicate'"),
    (["run", "{ROOT}/configs/feeding.yaml", "--quiet", "--log", "/dev/full"],
     "/dev/full: cannot write the log: No space left on device"),
    (["run", "{ROOT}/configs/feeding.yaml", "--quiet", "--log", "{d}/one.jsonl/x.jsonl"], "one.jsonl/x.jsonl"),
    (["reproduce", "--out", "/dev/full/study", "--rollouts", "1"], "cannot write results here: Not a directory"),
    (["compare", "{ROOT}/configs/feeding.yaml", "--out", "{d}/one.jsonl/cmp"], "cannot write results here"),
    (["study", "run", "{ROOT}/configs/study_paper.yaml", "--out", "{d}/one.jsonl", "--simulated", "1"],
     "one.jsonl: a file, not a folder: the study's participants each get a folder in it; choose another --out"),
])
def test_every_command_refuses_what_it_cannot_use(tmp_path, args, fragment):
    (tmp_path / "junk.jsonl").write_text("not json\n[\n", encoding="utf-8")
    (tmp_path / "one.jsonl").write_text('{"event": "session_start", "domain": "d", "policy": "p", "T": 0, "g_des": 0.5, '
                                        '"tau_w": 0.5}\n{"event": "session_end", "metrics": {}}\n', encoding="utf-8")
    (tmp_path / "study.yaml").write_text("wrong: 1\n", encoding="utf-8")
    (tmp_path / "bad_run.yaml").write_text("domain: {name: feeding}\nuser: {g_des: 3}\n", encoding="utf-8")
    code, _, err = run_cli([a.format(d=tmp_path, ROOT=ROOT) for a in args])
    refused(code, err, fragment)
    assert not (tmp_path / "o" / "MANIFEST.json").exists()


@pytest.fixture(scope="module")
def logged_run(tmp_path_factory):
    path = tmp_path_factory.mktemp("log") / "run.jsonl"
    code, _, err = run_cli(["run", ROOT / "configs" / "feeding.yaml", "--quiet", "--seed", "3", "--log", path])
    assert code == 0, err
    return [json.loads(line) for line in path.read_text().splitlines()]


@pytest.mark.parametrize("kind, field, value, fragment", [
    ("attempt", "success", None, "this 'attempt' event has no 'success' (true or false), which a replay reads"),
    ("step_end", "engagement", None, "this 'step_end' event has no 'engagement' (a number), which a replay reads"),
    ("decision", "t", "three", "this 'decision' event's 't' must be a whole number, got \"three\""),
    ("session_start", "T", None, "this 'session_start' event has no 'T' (a whole number)"),
    ("session_end", "metrics", {"satisfaction": "high"},
     "this 'session_end' event's 'metrics' must be a mapping of metric names to numbers, got {\"satisfaction\": \"high\"}"),
])
def test_replay_of_an_event_without_its_fields_names_the_file_and_line(tmp_path, logged_run, kind, field, value,
                                                                          fragment):
    events = [dict(e) for e in logged_run]
    line = next(i for i, e in enumerate(events) if e["event"] == kind)
    if value is None:
        del events[line][field]
    else:
        events[line][field] = value
    path = tmp_path / "changed.jsonl"
    path.write_text("".join(json.dumps(e) + "\n" for e in events), encoding="utf-8")
    code, out, err = run_cli(["replay", path])
    refused(code, err, f"{path}:{line + 1}: {fragment}", "docs/cli.md lists every event's fields")
    assert "metrics" not in out  # nothing half-replayed
