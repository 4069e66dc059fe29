"""The camera stream in the log and in exports: a feeding run through the fake camera
(``configs/feeding_camera.yaml``'s perception) logs each frame a decision used with
``--pictures``, and the export puts those frames on ``/camera/image``, each at its own stamp."""

from __future__ import annotations

import base64
import io
import json
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))

from export_helpers import read_mcap  # noqa: E402

from empc_core.config import parse_run_config  # noqa: E402
from empc_core.export import PictureLog, export_log  # noqa: E402
from empc_core.observers import JsonlLog, JsonlLogOptions  # noqa: E402
from empc_core.runner import build_session  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]

pytest.importorskip("cv2")
pytest.importorskip("mcap")


def camera_run(tmp_path: Path, steps: int = 3):
    data = yaml.safe_load((ROOT / "configs" / "feeding_camera.yaml").read_text(encoding="utf-8"))
    data["task"] = {"steps": steps}
    data["policy"] = {"name": "always_query"}  # some frames with a question, some retried
    log_path = tmp_path / "run.jsonl"
    log = JsonlLog(JsonlLogOptions(path=log_path))
    session = build_session(parse_run_config(data), extra_observers=[log])
    pictures = PictureLog(log)
    session.observers.append(pictures)
    camera = session.domain.camera_view.camera
    seen = {}
    latest = camera.latest

    def spy():
        frame = latest()
        if frame is not None:
            seen.setdefault((frame.digest(), frame.stamp), frame)
        return frame

    camera.latest = spy
    session.run()
    log.close()
    events = [json.loads(line) for line in log_path.read_text(encoding="utf-8").splitlines()]
    return log_path, events, seen


@pytest.mark.slow
def test_the_frames_a_feeding_run_used_are_logged_and_exported_on_their_own_channel(tmp_path):
    from PIL import Image

    log_path, events, seen = camera_run(tmp_path)
    used = [e["info"]["frame"] for e in events if e["event"] == "attempt"]
    assert used and all(set(f) == {"stamp", "width", "height", "digest", "source"} for f in used)
    frames = [e for e in events if e["event"] == "camera_frame"]
    # every frame a decision used, once each, in the order they were used
    distinct = list(dict.fromkeys((f["digest"], f["stamp"]) for f in used))
    assert len(distinct) == len(used) > 1  # (a new frame after every motion)
    assert [(f["digest"], f["stamp"]) for f in frames] == distinct
    for logged in frames:
        decision = events[events.index(logged) - 1]
        assert decision["event"] == "decision" and (decision["t"], decision["attempt"]) == (logged["t"],
                                                                                                logged["attempt"])
        frame = seen[(logged["digest"], logged["stamp"])]
        assert logged["stamp"] == pytest.approx(frame.stamp, abs=1e-6)
        assert logged["size"] == [640, 480] and logged["format"] == "jpeg"
        assert logged["frame_id"] == frame.info.frame_id == "camera_color_optical_frame"
        u0, v0, u1, v1 = logged["box"]
        assert 0 < u1 - u0 < 640 and u1 - u0 == pytest.approx(v1 - v0)
        picture = np.asarray(Image.open(io.BytesIO(base64.b64decode(logged["data"]))).convert("RGB"), dtype=float)
        assert picture.shape == frame.colour.shape
        assert np.abs(picture - frame.colour).mean() < 3.0  # the frame itself, through JPEG

    out = tmp_path / "run.mcap"
    export_log(log_path, out)
    messages = read_mcap(out)
    camera = [m for m in messages if m["topic"] == "/camera/image"]
    assert [m["data"]["data"] for m in camera] == [f["data"] for f in frames]
    assert all(m["schema"] == "foxglove.CompressedImage" and m["data"]["format"] == "jpeg"
               and m["data"]["frame_id"] == "camera_color_optical_frame" for m in camera)
    for m, f in zip(camera, frames):  # at the frame's stamp, not when the log wrote it
        stamp = m["data"]["timestamp"]
        assert m["log_time"] == round(f["stamp"] * 1e3) * 1_000_000
        assert stamp["sec"] * 1_000_000_000 + stamp["nsec"] == m["log_time"]
    assert [m["log_time"] for m in camera] == sorted(m["log_time"] for m in camera)
    # the schema of the logged event validates it
    from jsonschema import Draft202012Validator

    logged = [m for m in messages if m["topic"] == "/events/camera_frame"]
    assert len(logged) == len(frames)
    validator = Draft202012Validator(logged[0]["schema_data"])
    assert logged[0]["schema"] == "empc.camera_frame"
    assert not [e.message for m in logged for e in validator.iter_errors(m["data"])]
    # and each decision's sight, after its frame, under the schema its declaration (SIGHT) gives
    sights = [m for m in messages if m["topic"] == "/events/sight"]
    assert len(sights) == len([e for e in events if e["event"] == "decision"])
    assert {m["data"]["digest"] for m in sights} == {f["digest"] for f in frames}
    validator = Draft202012Validator(sights[0]["schema_data"])
    assert sights[0]["schema"] == "empc.sight"
    assert not [e.message for m in sights for e in validator.iter_errors(m["data"])]


def test_a_run_without_a_camera_logs_no_camera_frames(tmp_path):
    from empc_core.export.pictures import PictureLog as _PictureLog

    data = yaml.safe_load((ROOT / "configs" / "feeding_camera.yaml").read_text(encoding="utf-8"))
    data.pop("perception")
    data["task"] = {"steps": 2}
    log_path = tmp_path / "run.jsonl"
    log = JsonlLog(JsonlLogOptions(path=log_path))
    session = build_session(parse_run_config(data), extra_observers=[log])
    pictures = _PictureLog(log)
    session.observers.append(pictures)
    session.run()
    log.close()
    events = [json.loads(line) for line in log_path.read_text(encoding="utf-8").splitlines()]
    assert not [e for e in events if e["event"] == "camera_frame"]
    assert all("frame" not in e["info"] for e in events if e["event"] == "attempt")
