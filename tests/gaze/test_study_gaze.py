"""The camera in the protocol: declined consent and a missing camera leave the study going on,
logged; a redone calibration is added beside the first."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import pytest

from empc_core.study.protocol import SimulatedAgent, run_participant
from empc_core.study.schema import load_study
from empc_core.study.store import ParticipantStore, read_events

HERE = Path(__file__).parent


class _Declines(SimulatedAgent):
    def answer(self, item, spec, check, demo, context):
        if context.get("consent"):
            return False, 0.0
        return super().answer(item, spec, check, demo, context)


def _names(study):
    from empc_core.study.runs import _query_names

    return _query_names(study, str(HERE / "gaze_study.yaml"))


@pytest.mark.slow
def test_declined_camera_the_study_goes_on_without_gaze(tmp_path):
    study = load_study(HERE / "gaze_study.yaml")
    run_participant(study, HERE / "gaze_study.yaml", tmp_path, "sim-001", _Declines(study, 0, _names(study)))
    sub = tmp_path / "sim-001"
    assert json.loads((sub / "consent.json").read_text())["camera"] is False
    events = read_events(sub / "protocol.jsonl")
    assert any(e["event"] == "gaze_declined" for e in events)
    assert not list(sub.glob("gaze*.csv")) and not (sub / "gaze_calibration.jsonl").exists()
    assert (sub / "post-paper_post_study.json").exists()  # the rest of the study took place


@pytest.mark.slow
def test_a_redone_calibration_is_added(tmp_path):
    study = load_study(HERE / "gaze_study.yaml")
    names = _names(study)
    run_participant(study, HERE / "gaze_study.yaml", tmp_path, "sim-001", SimulatedAgent(study, 0, names))
    run_participant(study, HERE / "gaze_study.yaml", tmp_path, "sim-001", SimulatedAgent(study, 0, names),
                    redo_gaze=True)
    lines = (tmp_path / "sim-001" / "gaze_calibration.jsonl").read_text().splitlines()
    assert [json.loads(x)["number"] for x in lines] == [1, 2]


def test_no_camera_for_a_person_is_logged_and_the_run_goes_on(tmp_path):
    from empc_core.gaze.study import StudyGaze

    study = load_study(HERE / "gaze_study.yaml")
    study = study.model_copy(update={"gaze": study.gaze.model_copy(update={"camera": str(tmp_path / "no-camera")})})
    store = ParticipantStore(tmp_path, "P01")
    store.write_json("consent.json", {"camera": True, "video": False, "asked": []})
    said = []
    agent = SimpleNamespace(simulated=False, index=0, say=lambda text, ended=False: said.append(text),
                            ready=lambda spec: None)
    runner = SimpleNamespace(study=study, store=store, agent=agent, _emit=store.log)
    gaze = StudyGaze(runner)
    assert gaze.calibrate(SimpleNamespace(name="gaze_calibration")) == {"skipped": "no camera"}
    part = SimpleNamespace(name="run:1:E-MPC", k=1, condition="E-MPC")
    assert gaze.start_run(part) is False
    gaze.close()
    store.close()
    events = read_events(tmp_path / "P01" / "protocol.jsonl")
    unavailable = [e for e in events if e["event"] == "gaze_unavailable"]
    assert len(unavailable) == 1 and "OpenCV cannot open it" in unavailable[0]["what"]
    assert [e["part"] for e in events if e["event"] == "sync_mark"] == ["run:1:E-MPC"]
    assert said == ["Sync mark 1"]
