"""A feeding run on loopback through the fake robot's wrist camera (configs/feeding_ros2_camera.yaml):
the ros2 driver moves the fake robot, the ros2 camera receives what its wrist camera draws from
where the arm holds it, and every decision looks at the plate from the perception pose the arm
rests at; each question's crop shows its item (the item's true pixels, kept by the fake camera)."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from empc_core.testing import EventRecorder

pytest.importorskip("cv2")
pytest.importorskip("roslibpy")

ROOT = Path(__file__).resolve().parents[3]
CONFIG = ROOT / "configs" / "feeding_ros2_camera.yaml"


@pytest.mark.realtime
@pytest.mark.slow
def test_a_run_through_the_wrist_camera_asks_about_crops_that_show_each_item(tmp_path, watch):
    from empc_core.config import parse_run_config
    from empc_core.perception import mask_iou
    from empc_core.rehearse.rehearsal import fake_robot_from, wrist_camera_from
    from empc_core.runner import build_session
    from empc_feeding.camera_view import CameraCrop

    home = np.array(yaml.safe_load(CONFIG.read_text())["domain"]["options"]["execution"]["home_rad"])
    fake, what = fake_robot_from(CONFIG, port=0, speed=10.0)
    assert np.allclose(fake.positions, home, atol=0)  # the fake robot starts at the config's perception pose
    url = fake.start()
    publisher = wrist_camera_from(CONFIG, fake, rate_hz=5.0)
    shots, lock = [], threading.Lock()
    capture = publisher.camera.capture

    def kept():  # every picture the wrist camera draws, with its truth
        shot = capture()
        with lock:
            shots.append(shot)
            del shots[:-60]
        return shot

    publisher.camera.capture = kept
    data = yaml.safe_load(CONFIG.read_text())
    data["driver"]["options"]["url"] = data["perception"]["camera"]["options"]["url"] = url
    data["perception"]["camera"]["options"]["throttle_ms"] = 0
    data["perception"]["wait_s"] = 5.0
    data["policy"] = {"name": "always_query"}
    data["responder"] = {"name": "simulated_user", "options": {"point_noise_px": 0.0, "angle_noise_rad": 0.0,
                                                               "choice_error": 0.0}}
    data["safety"] = {"require_stop_device": False}
    data["task"] = {"steps": 3}
    session = build_session(parse_run_config(data), str(CONFIG), extra_observers=[rec := EventRecorder(as_logged=True)])
    domain = session.domain
    chain = domain.planner.chain
    asked, motions = watch(session, lambda request, attempt: (attempt.step.info["item"], attempt.observation.crop))
    publisher.start()
    try:
        session.run()
        camera = domain.camera_view.camera  # the run's end ended the camera's run: nothing more is read
        heard = dict(camera.received)
        time.sleep(0.6)  # (three pictures at 5 Hz)
        assert camera.received == heard and camera.latest() is None and "the run ended" in camera.problem
        first = len(asked)
        session.run()  # the session's next run (a study's next part) connects again and sees through it
        colour = camera.options.colour_topic
        assert camera.received[colour] > heard[colour] and len(asked) > first
    finally:
        publisher.close()
        domain.camera_view.camera.close()
        fake.stop()
    attempts = [e for e in rec.events if e["event"] == "attempt"]
    assert len(attempts) >= 3 and asked, [e.get("reason") for e in attempts]
    assert all(e["info"]["reach_ok"] for e in attempts)
    for name, crop in asked:
        assert isinstance(crop, CameraCrop)
        frame = crop.frame
        # looked at from the perception pose: the arm was at home when the picture was drawn
        assert np.allclose(frame.pose, chain.fk(home, "camera_color_frame"), atol=1e-6), name
        shot = min(shots, key=lambda s: abs(s.frame.stamp - frame.stamp))
        assert abs(shot.frame.stamp - frame.stamp) < 1e-6 and np.array_equal(shot.frame.colour, frame.colour)
        truth = shot.mask(name)
        assert truth.sum() > 200, name
        assert mask_iou(crop.frame_mask, truth) >= 0.9, name
        # every true pixel of the item is inside the crop shown
        rows, cols = np.nonzero(truth)
        u0, v0 = crop.origin
        side = crop.scale * crop.image.shape[1]
        assert cols.min() >= u0 and cols.max() + 1 <= u0 + side and rows.min() >= v0 and rows.max() + 1 <= v0 + side
    # every motion started and ended at the perception pose, none needed a move back first
    assert motions and all([phase for phase, _ in m.segments] == ["approach", "act", "home"] for m in motions)
    for m in motions:
        assert np.allclose(m.segments[0][1].positions[0], home) and np.allclose(m.segments[-1][1].positions[-1], home)
    from empc_core.drivers.joints import wrap_to_pi

    assert np.allclose(wrap_to_pi(np.asarray(fake.positions) - home), 0.0, atol=1e-6)  # (it reports joints wrapped)
    assert len(asked) == len(attempts)  # (always_query: one question per attempt)


@pytest.mark.subprocess
@pytest.mark.realtime
def test_the_configs_two_commands_run_through_the_wrist_camera(tmp_path):
    """``empc fake-robot configs/feeding_ros2_camera.yaml --camera`` and ``empc run`` of it, on a
    free port and with 2 steps: the fake robot starts at the perception pose, the run perceives
    through its wrist camera and the arm ends back there."""
    import re
    import subprocess
    import sys

    from empc_core.drivers.joints import wrap_to_pi

    home = np.array(yaml.safe_load(CONFIG.read_text())["domain"]["options"]["execution"]["home_rad"])
    fake = subprocess.Popen([sys.executable, "-m", "empc_core.cli", "fake-robot", str(CONFIG), "--port", "0",
                             "--camera", "--speed", "10"], cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        first = fake.stdout.readline() + fake.stdout.readline()
        match = re.search(r"kinova_gen3 \(7 joints\) at its home pose, with a wrist camera at 5 Hz on "
                          r"/camera/color/image_raw/compressed, rosbridge protocol on (ws://127\.0\.0\.1:\d+)", first)
        assert match, first
        fake.stdin.write("status\n")
        fake.stdin.flush()
        start = next(line for line in fake.stdout if "joints [" in line)
        data = yaml.safe_load(CONFIG.read_text())
        data["driver"]["options"]["url"] = data["perception"]["camera"]["options"]["url"] = match.group(1)
        data["task"] = {"steps": 2}
        copy = tmp_path / "feeding_ros2_camera.yaml"
        copy.write_text(yaml.safe_dump(data))
        run = subprocess.run([sys.executable, "-m", "empc_core.cli", "run", str(copy), "--log", str(tmp_path / "run.jsonl")],
                             cwd=ROOT, capture_output=True, text=True, timeout=180)
        assert run.returncode == 0, run.stderr
        assert "Skill Success        1.000" in run.stdout, run.stdout
        fake.stdin.write("status\nquit\n")
        fake.stdin.flush()
        out = fake.communicate(timeout=30)[0]
    finally:
        if fake.poll() is None:
            fake.kill()
    joints = [np.array(json.loads(re.search(r"joints (\[[^\]]*\])", text).group(1))) for text in (start, out)]
    for q in joints:  # (rounded to 1e-3 rad, reported wrapped to [-pi, pi])
        assert np.max(np.abs(wrap_to_pi(q - home))) <= 0.5e-3 + 1e-9, q
    attempts = [json.loads(line) for line in (tmp_path / "run.jsonl").read_text().splitlines()]
    attempts = [e for e in attempts if e["event"] == "attempt"]
    assert len(attempts) == 2 and all(e["info"]["frame"]["width"] == 640 for e in attempts)
    stamps = [e["info"]["frame"]["stamp"] for e in attempts]
    assert stamps[0] < stamps[1]  # (each decision took a picture of its own, after the last motion)
