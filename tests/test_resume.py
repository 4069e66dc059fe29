"""A session cut short resumes from its log: finished steps kept, the rest run as they would have."""

import json
from pathlib import Path

import pytest

from empc_core.config import load_run_config
from empc_core.errors import ConfigError
from empc_core.observers import JsonlLog, JsonlLogOptions
from empc_core.resume import ResumePoint
from empc_core.runner import build_session
from empc_core.viz.replay import read_sessions

ROOT = Path(__file__).resolve().parents[1]


def _cfg():
    cfg = load_run_config(ROOT / "configs" / "feeding.yaml")
    # a responder without noise: its answers do not depend on how many it gave before
    return cfg.model_copy(update={"responder": cfg.responder.model_copy(update={"options": {}})})


def _ends(path):
    out = []
    for line in Path(path).read_text().splitlines():
        try:
            event = json.loads(line)
        except ValueError:  # the line cut by the "crash"
            continue
        if event["event"] == "step_end":
            out.append({k: v for k, v in event.items() if k not in ("run_id", "logged_at")})
    return out


ABSTRACT = {"model": "abstract", "p_success": 0.5}  # many failures and forced retries


@pytest.mark.timeout(600)
@pytest.mark.slow
@pytest.mark.parametrize("domain_options,policy_options", [
    (None, {}), (ABSTRACT, {}), (ABSTRACT, {"retries_in_prediction": True})])  # (the per-skill retry counts)
def test_a_run_cut_anywhere_resumes_to_the_uninterrupted_steps_and_metrics(tmp_path, domain_options, policy_options):
    cfg = _cfg()
    cfg = cfg.model_copy(update={"policy": cfg.policy.model_copy(update={"options": policy_options})})
    if domain_options is not None:
        # 10 steps of seed 0: 6 forced retries in 72–75 lines, and the retry-aware prediction
        # asks differently from step 5 on (checked below), so the restored retry counts matter
        cfg = cfg.model_copy(update={"domain": cfg.domain.model_copy(update={"options": domain_options}),
                                     "task": cfg.task.model_copy(update={"steps": 10}), "seed": 0})
    full = tmp_path / "full.jsonl"
    whole = build_session(cfg, extra_observers=[JsonlLog(JsonlLogOptions(path=full))]).run()
    if policy_options.get("retries_in_prediction"):
        plain = tmp_path / "plain.jsonl"
        one_attempt = cfg.model_copy(update={"policy": cfg.policy.model_copy(update={"options": {}})})
        build_session(one_attempt, extra_observers=[JsonlLog(JsonlLogOptions(path=plain))]).run()
        assert _decisions(plain) != _decisions(full)
    lines = full.read_text().splitlines()
    tried = 0
    answered_whole = _answered(full)
    for cut in range(2, len(lines) - 1):  # a cut after every line: between steps, mid-step, before the end
        part = tmp_path / f"cut{cut}.jsonl"
        part.write_text("\n".join(lines[:cut]) + "\n" + lines[cut][: len(lines[cut]) // 2])  # last line cut mid-way
        before = part.read_bytes()
        events = [e for s in read_sessions(part, warn=lambda text: None) for e in s]
        point = ResumePoint.from_events(events, str(part))
        resumed = build_session(cfg, extra_observers=[JsonlLog(JsonlLogOptions(path=part))]).run(resume=point)
        tried += 1
        assert part.read_bytes().startswith(before)  # appended only: nothing before the cut changed
        assert _ends(part) == _ends(full)  # no step lost, none run twice, the rest as uninterrupted
        assert resumed.metrics.as_dict() == whole.metrics.as_dict()
        got = _answered(part)  # every question answered once: none asked again
        assert [a[1:] for a in got] == [a[1:] for a in answered_whole]
        assert len({a[0] for a in got}) == len(got)  # (one left unanswered at the cut is asked anew, numbered anew)
        starts = [json.loads(x) for x in part.read_text().splitlines()[cut:] if '"session_start"' in x]
        assert starts and starts[-1]["resumed_at_step"] == point.next_step
    assert tried >= 40


def _decisions(path):
    return [(e["t"], e["attempt"], e["query"]) for e in map(json.loads, Path(path).read_text().splitlines())
            if e["event"] == "decision"]


def _answered(path):
    out = []
    for line in Path(path).read_text().splitlines():
        try:
            event = json.loads(line)
        except ValueError:
            continue
        if event["event"] == "answer" and event["answered"]:
            out.append((event["query_id"], event["t"], event["attempt"], event["query"]))
    return out


@pytest.mark.slow
def test_resume_refuses_a_finished_run_and_a_log_of_another_run(tmp_path):
    cfg = _cfg()
    log = tmp_path / "run.jsonl"
    build_session(cfg, extra_observers=[JsonlLog(JsonlLogOptions(path=log))]).run()
    events = read_sessions(log)[0]
    with pytest.raises(ConfigError, match="the run finished; there is nothing to resume"):
        ResumePoint.from_events(events, "run.jsonl")
    cut = [e for e in events if e["event"] != "session_end"]
    point = ResumePoint.from_events(cut[: len(cut) // 2], "run.jsonl")
    other = cfg.model_copy(update={"domain": cfg.domain.model_copy(
        update={"options": {**cfg.domain.options, "plate": "fruit_salad"}})})
    with pytest.raises(ValueError, match="not the same run"):
        build_session(other).run(seed=point.seed, resume=point)
    with pytest.raises(ConfigError, match="no session_start"):
        ResumePoint.from_events([e for e in cut if e["event"] != "session_start"], "x.jsonl")


@pytest.mark.slow
def test_the_cut_steps_answers_count_in_engagement_and_in_its_record(tmp_path):
    cfg = _cfg()
    full = tmp_path / "full.jsonl"
    build_session(cfg, extra_observers=[JsonlLog(JsonlLogOptions(path=full))]).run()
    events = read_sessions(full)[0]
    first_answer = next(i for i, e in enumerate(events) if e["event"] == "answer")
    point = ResumePoint.from_events(events[: first_answer + 1])
    assert point.next_step == 0 and point.answered == ((events[first_answer]["t"], events[first_answer]["query"]),)
    assert point.query_id == events[first_answer]["query_id"]
