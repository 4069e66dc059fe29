"""The targets from a calibration: directions and radii, the nearest target within its radius,
stored append-only (the last counts), and a calibrated setup classifying real-face frames."""

from __future__ import annotations

import math

import numpy as np
import pytest

from empc_core.gaze.render import turn_face
from empc_core.gaze.targets import (NO_FACE, NO_HIT, Calibration, Target, angle_between, calibrate, direction,
                                    load_calibration, save_calibration)

from .conftest import AXES


def test_directions_and_angles():
    assert angle_between(direction(0, 0), direction(30, 0)) == pytest.approx(30)
    assert angle_between(direction(0, 0), direction(0, -20)) == pytest.approx(20)
    assert angle_between(direction(10, 10), direction(10, 10)) == pytest.approx(0, abs=1e-4)


def test_calibrate_direction_radius_and_classify():
    rng = np.random.default_rng(1)
    samples = {"robot": [(-40 + rng.normal(0, 2), -30 + rng.normal(0, 2)) for _ in range(60)],
               "plate": [(0 + rng.normal(0, 2), -45 + rng.normal(0, 2)) for _ in range(60)] + [(math.nan, math.nan)] * 3}
    cal = calibrate(samples, spread=1.5, min_radius_deg=5.0)
    robot, plate = cal.targets
    assert (robot.yaw, robot.pitch) == pytest.approx((-40, -30), abs=1.0)
    assert plate.frames == 60 and plate.no_face == 3
    # the radius: 1.5 x the 95th percentile angle of the frames from the direction
    d = direction(*np.array(samples["robot"]).T)
    assert robot.radius_deg == pytest.approx(1.5 * np.percentile(angle_between(d, direction(robot.yaw, robot.pitch)),
                                                                 95), abs=1e-2)
    got = cal.classify([-40, -38, 0, 20, math.nan], [-30, -31, -45, 0, math.nan])
    assert got.tolist() == ["robot", "robot", "plate", NO_HIT, NO_FACE]


def test_nearest_target_wins_where_radii_overlap():
    cal = Calibration((Target("robot", 0.0, 0.0, 20.0), Target("tablet", 10.0, 0.0, 20.0)))
    assert cal.classify([4.0, 6.0], [0.0, 0.0]).tolist() == ["robot", "tablet"]


def test_too_few_faces_names_the_target():
    with pytest.raises(ValueError, match="target 'tablet': 2 frames with a face of 10"):
        calibrate({"tablet": [(0.0, 0.0)] * 2 + [(math.nan, math.nan)] * 8})


def test_stored_append_only_the_last_counts(tmp_path):
    path = tmp_path / "gaze_calibration.jsonl"
    assert load_calibration(path) is None
    save_calibration(path, Calibration((Target("robot", 1.0, 2.0, 9.0),), {"number": 1}))
    save_calibration(path, Calibration((Target("robot", 5.0, 6.0, 7.0),), {"number": 2}))
    assert len(path.read_text().splitlines()) == 2
    last = load_calibration(path)
    assert last.targets[0].yaw == 5.0 and last.meta["number"] == 2


@pytest.mark.slow
def test_a_calibrated_setup_classifies_real_face_frames(astronaut, landmarker, face_centre):
    """Calibrate on frames of the astronaut turned toward three targets, then classify other
    frames turned toward them (and away from them): the estimator's own bias is in both."""
    directions = {"robot": (-25.0, 0.0), "plate": (0.0, -15.0), "tablet": (25.0, 0.0)}
    rng = np.random.default_rng(3)

    def poses(yaw, pitch, n):
        out = []
        for _ in range(n):
            p = landmarker.pose(turn_face(astronaut, face_centre, AXES, pitch=pitch + rng.normal(0, 1.5),
                                          yaw=yaw + rng.normal(0, 1.5)))
            out.append((p.yaw, p.pitch) if p is not None else (math.nan, math.nan))
        return out

    cal = calibrate({name: poses(y, p, 8) for name, (y, p) in directions.items()})
    for name, (y, p) in directions.items():
        test = np.array(poses(y, p, 4))
        assert cal.classify(test[:, 0], test[:, 1]).tolist() == [name] * 4
    away = np.array(poses(0.0, 15.0, 2))  # looking up, at none of them
    assert cal.classify(away[:, 0], away[:, 1]).tolist() == [NO_HIT] * 2
