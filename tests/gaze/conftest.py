"""Shared fixtures: a real face photograph (scikit-image's astronaut) and a landmarker."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mediapipe.python.solutions.face_mesh", reason="the gaze extra (pip install 'empc[gaze]')")
skimage_data = pytest.importorskip("skimage.data", reason="scikit-image (the test extra)")

# The render of a turning head (empc_core.gaze.render): an ellipsoid over the astronaut's face,
# 110 px across, 170 px tall, 240 px deep (a head is deeper than it is wide).
AXES = (55.0, 85.0, 120.0)


@pytest.fixture(scope="session")
def astronaut() -> np.ndarray:
    return skimage_data.astronaut()


@pytest.fixture(scope="session")
def landmarker():
    from empc_core.gaze.landmarks import FaceLandmarker

    lm = FaceLandmarker(video=False)
    yield lm
    lm.close()


@pytest.fixture(scope="session")
def face_centre(astronaut, landmarker) -> tuple[float, float]:
    points = landmarker.landmarks(astronaut)
    assert points is not None
    return float(points[:, 0].mean()), float(points[:, 1].mean())
