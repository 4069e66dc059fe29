"""One participant's protocol: written as it happens, resumed after a crash without losing or
repeating anything."""

import json
from pathlib import Path

import pytest

from empc_core.errors import ConfigError
from empc_core.study.protocol import SimulatedAgent, parts_of, run_participant
from empc_core.study.runs import run_simulated
from empc_core.study.schema import load_study, parse_study
from empc_core.study.store import read_events

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
SHORT = HERE / "short_study.yaml"
QUERIES = ["shape_mcq", "draw_points"]


class Crash(Exception):
    pass


class CrashingAgent(SimulatedAgent):
    """Dies (as a killed process would: nothing after this point is written) at the n-th answer."""

    def __init__(self, study, index, at_answer):
        super().__init__(study, index, QUERIES)
        self.left = at_answer

    def answer(self, *args):
        self.left -= 1
        if self.left < 0:
            raise Crash()
        return super().answer(*args)


def _crash_in_run(k, at_step):
    def hook(session):
        if not session.observers[-1].path.name.startswith(f"run-{k}-"):
            return

        class Dies:
            def on_event(self, event):
                if event["event"] == "step_end" and event["t"] == at_step:
                    raise Crash()

            def close(self):
                pass

        session.observers.append(Dies())

    return hook


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def _check_complete(folder: Path, study, uninterrupted: Path, kills_per_log: int = 0):
    events = read_events(folder / "protocol.jsonl")
    done = [e["part"] for e in events if e["event"] == "part_done"]
    info = json.loads((folder / "participant.json").read_text())
    assert done == [p.name for p in parts_of(study, info["order"])]  # every part once, in order
    answers = [(e["part"], e["item"]) for e in events if e["event"] == "answer"]
    assert len(answers) == len(set(answers))  # no question asked twice
    for k, name in enumerate(info["order"], 1):
        path = folder / f"run-{k}-{name}.jsonl"
        log = read_events(path)
        # a SIGKILL can cut a line longer than a page mid-write; the resumed run starts on a new line,
        # the readers skip the cut one, and the step it belonged to is done again (counted below)
        lines = [x for x in path.read_bytes().split(b"\n") if x.strip()]
        assert len(lines) - len(log) <= kills_per_log, (path, len(lines) - len(log))
        ends = [e["t"] for e in log if e["event"] == "step_end"]
        assert ends == sorted(set(ends)) == list(range(1, study.base_run("x").task.steps + 1))  # each step once
    # and the answers and the runs' steps equal those of a run that was never interrupted
    strip = lambda e: {k: v for k, v in e.items() if k not in ("at", "logged_at", "run_id", "response_time_s")}
    assert [strip(e) for e in events if e["event"] == "answer"] == \
        [strip(e) for e in read_events(uninterrupted / "protocol.jsonl") if e["event"] == "answer"]
    for name in ("calibration.json", "participant.json"):
        a, b = json.loads((folder / name).read_text()), json.loads((uninterrupted / name).read_text())
        a.pop("study_file", None), b.pop("study_file", None)
        assert a == b


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("whole")
    study = load_study(SHORT)
    run_participant(study, SHORT, out, "P01", SimulatedAgent(study, 0, QUERIES))
    return out / "P01"


@pytest.mark.slow
@pytest.mark.parametrize("at_answer", [1, 3, 6, 13])
def test_killed_during_questions_resumes_without_losing_or_repeating(tmp_path, uninterrupted, at_answer):
    study = load_study(SHORT)
    with pytest.raises(Crash):
        run_participant(study, SHORT, tmp_path, "P01", CrashingAgent(study, 0, at_answer))
    before = _snapshot(tmp_path / "P01")
    run_participant(study, SHORT, tmp_path, "P01", SimulatedAgent(study, 0, QUERIES))
    after = _snapshot(tmp_path / "P01")
    for name, data in before.items():  # nothing written before the crash changed: logs only grew
        assert after[name].startswith(data), name
    _check_complete(tmp_path / "P01", study, uninterrupted)


@pytest.mark.slow
@pytest.mark.parametrize("k,at_step", [(1, 1), (2, 2)])
def test_killed_mid_condition_resumes_at_the_unfinished_step(tmp_path, uninterrupted, k, at_step):
    study = load_study(SHORT)
    from empc_core.study import protocol

    with pytest.raises(Crash):
        protocol._Runner(study, str(SHORT), tmp_path, "P01", SimulatedAgent(study, 0, QUERIES),
                         session_hook=_crash_in_run(k, at_step)).run()
    before = _snapshot(tmp_path / "P01")
    run_participant(study, SHORT, tmp_path, "P01", SimulatedAgent(study, 0, QUERIES))
    after = _snapshot(tmp_path / "P01")
    for name, data in before.items():
        assert after[name].startswith(data), name
    events = read_events(tmp_path / "P01" / "protocol.jsonl")
    assert [e["at_step"] for e in events if e["event"] == "run_resumed"] == [at_step]
    _check_complete(tmp_path / "P01", study, uninterrupted)


def test_a_changed_study_file_is_refused_for_a_started_participant(tmp_path):
    copy = tmp_path / "study.yaml"
    copy.write_text(SHORT.read_text())
    study = load_study(copy)
    with pytest.raises(Crash):
        run_participant(study, copy, tmp_path / "out", "P01", CrashingAgent(study, 0, 1))
    copy.write_text(SHORT.read_text() + "\n# edited\n")
    with pytest.raises(ConfigError, match="the study file changed since participant P01 started"):
        run_participant(study, copy, tmp_path / "out", "P01", SimulatedAgent(study, 0, QUERIES))


@pytest.mark.slow
def test_participant_ids_are_pseudonymous_and_enrolment_numbers_persist(tmp_path):
    study = load_study(SHORT)
    with pytest.raises(ConfigError, match="pseudonymous ID"):
        run_participant(study, SHORT, tmp_path, "Jane Doe", SimulatedAgent(study, 0, QUERIES))
    ids = run_simulated(study, SHORT, tmp_path, 3)
    infos = [json.loads((tmp_path / i / "participant.json").read_text()) for i in ids]
    assert [i["index"] for i in infos] == [0, 1, 2]
    assert [i["order"][0] for i in infos] == ["WorkloadAware", "E-MPC", "WorkloadAware"]
    assert [i["between"]["level"] for i in infos] == ["thanksgiving", "fruit_salad", "fruit_salad"]
    stamp = {i: (tmp_path / i / "protocol.jsonl").read_bytes() for i in ids}
    run_simulated(study, SHORT, tmp_path, 3)  # all complete: nothing is redone
    for i in ids:
        assert (tmp_path / i / "protocol.jsonl").read_bytes().startswith(stamp[i])
        assert read_events(tmp_path / i / "protocol.jsonl")[-1]["event"] != "part_start"


@pytest.mark.slow
def test_the_calibration_sets_the_runs_g_des_tau_w_and_impacts(tmp_path):
    study = load_study(ROOT / "configs" / "study_paper.yaml")
    run_participant(study, ROOT / "configs" / "study_paper.yaml", tmp_path, "P01", SimulatedAgent(study, 0, QUERIES))
    cal = json.loads((tmp_path / "P01" / "calibration.json").read_text())
    start = next(json.loads(x) for x in (tmp_path / "P01" / "run-1-WorkloadAware.jsonl").read_text().splitlines()
                 if '"session_start"' in x)
    assert start["g_des"] == cal["answers"]["g_des"] / 100 and start["tau_w"] == cal["answers"]["tau_w"] / 100
    assert cal["mapped"]["impacts.draw_points"] == cal["answers"]["impact_draw_points"] / 100


def test_study_file_errors_name_the_key_and_what_is_allowed():
    base = load_study(SHORT).model_dump(mode="json", exclude_none=True)
    bad = {**base, "conditions": [base["conditions"][0], base["conditions"][0]]}
    with pytest.raises(ConfigError, match="'WorkloadAware' is given twice"):
        parse_study(bad, "s.yaml")
    bad = {**base, "questionnaires": {"after_condition": ["nasa_tlx"]}}
    with pytest.raises(ConfigError, match=r"s.yaml: questionnaires.after_condition: unknown instrument 'nasa_tlx'; known: "):
        parse_study(bad, "s.yaml")
    bad = {**base, "between": {"key": "domain.colour", "levels": ["x"]}}
    with pytest.raises(ConfigError, match=r"between.key: 'domain.colour' is not a key of the run config"):
        parse_study(bad, "s.yaml")
    bad = {**base, "calibration": [{**base["calibration"][0], "kind": "rating"}]}
    with pytest.raises(ConfigError, match="kind must be 'level'"):
        parse_study(bad, "s.yaml")
    bad = {**base, "conditions": [{"name": "X", "policy": {"name": "empc"}, "colour": 1}]}
    with pytest.raises(ConfigError, match=r"conditions.0.colour: unknown key 'colour'; allowed keys: name, policy"):
        parse_study(bad, "s.yaml")


def test_a_rehearsal_refuses_what_the_real_run_would_refuse_before_anyone_starts(tmp_path):
    # simulated participants answer through simulated_user, so the study's own responder (the
    # tablet) is checked apart; an impact range of a query the domain lacks would go unused
    base = load_study(SHORT).model_dump(mode="json", exclude_none=True)
    run = {**base["run"], "responder": {"name": "tablet", "options": {"on_timeout": "wiat"}}}
    with pytest.raises(ConfigError, match=r"s.yaml: run.responder.options.on_timeout: Input should be 'wait' or "
                                          r"'proceed' \(got 'wiat'\)"):
        run_simulated(parse_study({**base, "run": run}, "s.yaml"), "s.yaml", tmp_path / "a", 1)
    simulated = {**base.get("simulated", {}), "impacts": {"draw_pointz": [0.5, 0.6]}}
    with pytest.raises(ConfigError, match=r"s.yaml: simulated.impacts: 'draw_pointz' is not a query type of the "
                                          r"domain; it has \["):
        run_simulated(parse_study({**base, "simulated": simulated}, "s.yaml"), "s.yaml", tmp_path / "b", 1)
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
