"""Head pose: the angle conventions, solvePnP on exact projections, and MediaPipe + solvePnP on
frames of a real face turned by known angles (scikit-image's astronaut on an ellipsoid)."""

from __future__ import annotations

import numpy as np
import pytest

from empc_core.gaze.headpose import FACE_MODEL, camera_matrix, euler_from_rotation, head_pose, rotation_from_euler
from empc_core.gaze.render import turn_face

from .conftest import AXES


@pytest.mark.parametrize("angles", [(10, 20, 5), (-15, -30, -10), (0, 45, 0), (25, -5, 12)])
def test_euler_round_trip_and_pnp_on_exact_projections(angles):
    import cv2

    rotation = rotation_from_euler(*angles)
    assert np.allclose(rotation @ rotation.T, np.eye(3))
    assert np.allclose(euler_from_rotation(rotation), angles)
    rvec, _ = cv2.Rodrigues(rotation)
    k = camera_matrix(640, 480)
    points, _ = cv2.projectPoints(FACE_MODEL, rvec, np.array([[10.0], [-5.0], [600.0]]), k, np.zeros(4))
    pose = head_pose(points.reshape(-1, 2), 640, 480)
    assert (pose.pitch, pose.yaw, pose.roll) == pytest.approx(angles, abs=1e-4)
    assert pose.reprojection_px < 1e-6


def test_the_conventions_in_the_image():
    """Yaw > 0 moves the nose toward the image's right of the eyes; pitch > 0 moves it up."""
    model = FACE_MODEL
    nose, eyes = 0, [7, 8]
    turned = model @ rotation_from_euler(0, 20, 0).T
    assert turned[nose, 0] > turned[eyes, 0].mean() + 1
    up = model @ rotation_from_euler(20, 0, 0).T
    assert up[nose, 1] - up[eyes, 1].mean() < model[nose, 1] - model[eyes, 1].mean() - 1


def _estimate(astronaut, landmarker, centre, **turn):
    pose = landmarker.pose(turn_face(astronaut, centre, AXES, **turn))
    assert pose is not None, f"no face found after the turn {turn}"
    return pose


@pytest.mark.slow
def test_yaw_and_pitch_follow_known_turns(astronaut, landmarker, face_centre):
    """Measured (benchmarks/gaze_accuracy.py, docs/study.md): yaw within 4.7° over ±30° (pitch
    drifting up to 7.2° at ±30°), pitch within 7.3° over ±20° (yaw drifting up to 3.2°); the
    frontal photograph's own pose is the zero. The bounds leave 1–2° of room."""
    base = landmarker.pose(astronaut)
    for yaw in (-30, -20, -10, 10, 20, 30):
        pose = _estimate(astronaut, landmarker, face_centre, yaw=yaw)
        assert pose.yaw - base.yaw == pytest.approx(yaw, abs=6.0)
        assert abs(pose.pitch - base.pitch) <= 8.5
    estimates = []
    for pitch in (-20, -10, 10, 20):
        pose = _estimate(astronaut, landmarker, face_centre, pitch=pitch)
        assert pose.pitch - base.pitch == pytest.approx(pitch, abs=9.0)
        assert abs(pose.yaw - base.yaw) <= 6.0
        estimates.append(pose.pitch)
    assert estimates == sorted(estimates)  # monotone in the true pitch


def test_frames_without_a_face_are_counted_not_guessed(astronaut, landmarker):
    from empc_core.gaze.frames import Frames, poses_of_frames

    rng = np.random.default_rng(0)
    blank = np.full_like(astronaut, 127)
    noise = rng.integers(0, 256, astronaut.shape, dtype=np.uint8)
    sequence = [(0.0, astronaut), (0.1, blank), (0.2, noise), (0.3, astronaut), (0.4, blank)]
    frames = Frames.from_rows(list(poses_of_frames(sequence, landmarker)))
    assert frames.face.tolist() == [True, False, False, True, False]
    assert np.isnan(frames.yaw[[1, 2, 4]]).all() and np.isfinite(frames.yaw[[0, 3]]).all()
    assert frames.longest_gap_s() == pytest.approx(0.2)


def test_a_video_file_round_trip(tmp_path, astronaut, face_centre):
    """A video the test writes (MJPG in AVI) read back: frame times from the start time, faces
    counted, and the per-frame CSV reads back what was written."""
    import cv2

    from empc_core.gaze.frames import poses_of_video, read_frames_csv, write_frames_csv

    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, astronaut.shape[1::-1])
    assert writer.isOpened()
    turns = [0, 15, None, -15, 0]
    for yaw in turns:
        frame = np.zeros_like(astronaut) if yaw is None else turn_face(astronaut, face_centre, AXES, yaw=yaw)
        writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
    writer.release()
    rows = poses_of_video(path, start_time=1000.0)
    assert [r[0] for r in rows] == pytest.approx([1000.0, 1000.1, 1000.2, 1000.3, 1000.4])
    assert [r[1] for r in rows] == [1, 1, 0, 1, 1]
    assert rows[1][3] > rows[0][3] + 5 and rows[3][3] < rows[0][3] - 5
    frames = read_frames_csv(write_frames_csv(tmp_path / "frames.csv", rows))
    assert frames.face.sum() == 4 and frames.yaw[1] == pytest.approx(rows[1][3], abs=1e-4)
