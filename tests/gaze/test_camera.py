"""Bad input at the camera and at an attached video: clear messages, nothing lost."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from empc_core.errors import ConfigError
from empc_core.gaze.camera import CameraCapture, CameraError
from empc_core.gaze.frames import read_frames_csv
from empc_core.gaze.render import turn_face

from .conftest import AXES


def _video(path, astronaut, centre, n=10, fps=10.0, blank=()):
    import cv2

    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, astronaut.shape[1::-1])
    for i in range(n):
        frame = np.zeros_like(astronaut) if i in blank else turn_face(astronaut, centre, AXES, yaw=(i % 5) * 5.0)
        writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
    writer.release()
    return path


def test_no_camera_is_a_clear_error(tmp_path):
    with pytest.raises(CameraError, match=r"camera '.*nothing.avi': OpenCV cannot open it .* goes on without gaze"):
        CameraCapture(str(tmp_path / "nothing.avi"))


@pytest.mark.realtime
def test_a_camera_that_stops_keeps_every_frame_and_says_so(tmp_path, astronaut, face_centre, landmarker):
    """A video file stands in for a camera (OpenCV opens both alike) and runs out: the capture
    ends by itself after stall_s, every frame read is in the file, the problem is reported."""
    source = _video(tmp_path / "cam.avi", astronaut, face_centre, n=6, blank={3})
    problems = []
    cam = CameraCapture(str(source), fps=30, stall_s=0.3, on_problem=lambda kind, text: problems.append((kind, text)),
                        landmarker=landmarker)
    before = time.time()
    cam.run_into(tmp_path / "gaze.csv", tmp_path / "video.avi")
    deadline = time.monotonic() + 20
    while not problems and time.monotonic() < deadline:
        time.sleep(0.05)
    cam.close()
    assert problems and problems[0][0] == "camera_stopped" and "frames are kept" in problems[0][1]
    frames = read_frames_csv(tmp_path / "gaze.csv")
    assert len(frames) == cam.frames == 5  # the first frame was read when the camera was opened
    assert frames.face.tolist() == [True, True, False, True, True]
    assert before <= frames.time[0] <= frames.time[-1] <= time.time()
    assert (tmp_path / "video.avi").stat().st_size > 0


@pytest.mark.slow
def test_attach_video_checks_the_clock(tmp_path, astronaut, face_centre, landmarker):
    from empc_core.gaze.attach import attach_video
    from empc_core.study.runs import run_simulated
    from empc_core.study.schema import load_study
    from empc_core.study.store import ParticipantStore, read_events

    from .test_analysis import HERE

    study_file = HERE.parent / "study" / "short_study.yaml"
    run_simulated(load_study(study_file), study_file, tmp_path / "s", 1)
    sub = tmp_path / "s" / "sim-001"
    order = json.loads((sub / "participant.json").read_text())["order"]
    run = read_events(sub / f"run-1-{order[0]}.jsonl")
    t0 = next(e["logged_at"] for e in run if e["event"] == "session_start")
    video = _video(tmp_path / "lab.avi", astronaut, face_centre, n=10, fps=10.0)
    with pytest.raises(ConfigError, match="give --start .* or --sync-at"):
        attach_video(tmp_path / "s", "sim-001", 1, video, landmarker=landmarker)
    with pytest.raises(ConfigError, match="no sync_mark logged for run:1:"):
        attach_video(tmp_path / "s", "sim-001", 1, video, sync_at=0.5, landmarker=landmarker)
    with pytest.raises(ConfigError, match="the video's clock does not match the log's"):
        attach_video(tmp_path / "s", "sim-001", 1, video, start=t0 - 3600, landmarker=landmarker)
    store = ParticipantStore(tmp_path / "s", "sim-001")
    store.log({"event": "sync_mark", "part": f"run:1:{order[0]}"})
    store.close()
    mark = [e for e in read_events(sub / "protocol.jsonl") if e.get("event") == "sync_mark"][-1]["at"]
    with pytest.raises(ConfigError, match=r"\+5\.000 s, more than --tolerance 1 s"):
        attach_video(tmp_path / "s", "sim-001", 1, video, start=mark + 5.0 - 0.2, sync_at=0.2, landmarker=landmarker)
    assert not (sub / f"gaze-1-{order[0]}.csv").exists()  # nothing written by a refused attach
    path, summary = attach_video(tmp_path / "s", "sim-001", 1, video, start=t0, landmarker=landmarker)
    assert path.name == f"gaze-1-{order[0]}.csv" and summary["frames"] == 10 and summary["faces"] == 10
    assert read_frames_csv(path).time[0] == pytest.approx(t0, abs=1e-5)
    with pytest.raises(ConfigError, match="already there .* never overwritten"):
        attach_video(tmp_path / "s", "sim-001", 1, video, start=t0, landmarker=landmarker)
    assert any(e.get("event") == "video_attached" for e in read_events(sub / "protocol.jsonl"))
