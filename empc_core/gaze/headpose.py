"""Head pose from face landmarks: OpenCV's ``solvePnP`` on a generic 3-D face model.

Thirteen rigid landmarks of MediaPipe's 468-point face mesh (nose, forehead, chin, the eye
corners, the cheeks' edges) are matched to the same vertices of MediaPipe's canonical face model
(an average adult face), in the camera's axes: x to the image's right, y down, z away from the
camera; OpenCV's SQPnP solver finds the rotation (globally, no starting guess). A face looking straight into the camera has rotation ``R = I`` and pitch = yaw = roll = 0.

Angles in degrees, ``R = Rz(roll) · Ry(yaw) · Rx(pitch)``:

* **yaw**: turning about the vertical axis, positive when the face turns toward the image's
  right (the person's own left when they face the camera);
* **pitch**: nodding about the horizontal axis, positive when the face turns up;
* **roll**: tilting in the image plane, positive clockwise in the image.

The camera's focal length defaults to the image width in pixels (about a 53° horizontal field
of view, a typical webcam) with the principal point at the image centre and no distortion; a
lab with a calibrated camera passes its own matrix.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["FACE_MODEL", "MESH_INDICES", "HeadPose", "camera_matrix", "euler_from_rotation",
           "rotation_from_euler", "head_pose"]

# Face-mesh landmark -> (x right, y down, z away from the camera) [mm], the nose tip at the
# origin: vertices of MediaPipe's canonical face model
# (mediapipe/modules/face_geometry/data/canonical_face_model.obj, Apache-2.0, Copyright 2020 The
# MediaPipe Authors; vertex i is landmark i), cm turned to mm and y, z to the camera's axes. Only
# rigid points: the mouth moves with speech and smiles, so its corners are left out.
_MODEL = (
    (1, (0.0000, -0.0000, -0.0000)),  # nose tip
    (4, (0.0000, -6.6369, -1.1098)),  # nose tip, lower
    (6, (0.0000, -36.0012, 16.8698)),  # nose bridge
    (168, (0.0000, -43.9789, 22.3959)),  # between the eyes
    (10, (0.0000, -93.8864, 29.9407)),  # top of the forehead
    (151, (0.0000, -76.7225, 24.4829)),  # forehead
    (152, (0.0000, 82.7651, 32.1111)),  # chin
    (33, (-44.4586, -37.9086, 43.0218)),  # the person's right eye, outer corner (the image's left)
    (263, (44.4586, -37.9086, 43.0218)),  # the left eye, outer corner
    (133, (-18.5643, -37.1211, 37.1770)),  # the right eye, inner corner
    (362, (18.5643, -37.1211, 37.1770)),  # the left eye, inner corner
    (234, (-76.6418, -18.0000, 99.1147)),  # the right cheek's edge
    (454, (76.6418, -18.0000, 99.1147)),  # the left cheek's edge
)
MESH_INDICES = tuple(i for i, _ in _MODEL)
"""The face-mesh landmarks used, in the order of :data:`FACE_MODEL`'s rows."""
FACE_MODEL = np.array([p for _, p in _MODEL])
"""The generic face, shape (13, 3) [mm]."""


@dataclass(frozen=True)
class HeadPose:
    """One frame's head pose: pitch, yaw and roll [deg]; ``reprojection_px``: RMS distance of
    the model's points from their landmarks after the fit [px]."""

    pitch: float
    yaw: float
    roll: float
    reprojection_px: float


def camera_matrix(width: int, height: int, focal_px: float | None = None) -> np.ndarray:
    """A pinhole camera, shape (3, 3): focal length ``focal_px`` (default: the width) and the
    principal point at the image centre."""
    f = float(width if focal_px is None else focal_px)
    return np.array([[f, 0.0, width / 2.0], [0.0, f, height / 2.0], [0.0, 0.0, 1.0]])


def rotation_from_euler(pitch: float, yaw: float, roll: float) -> np.ndarray:
    """``Rz(roll) · Ry(yaw) · Rx(pitch)`` (degrees in, shape (3, 3) out), the axes of this module."""
    p, y, r = np.radians([pitch, yaw, roll])
    # pitch positive = face up: with y pointing down, that is a negative turn about x
    rx = np.array([[1, 0, 0], [0, np.cos(-p), -np.sin(-p)], [0, np.sin(-p), np.cos(-p)]])
    # yaw positive = face toward the image's right: the nose (nearest the camera, -z) moves to +x
    ry = np.array([[np.cos(-y), 0, np.sin(-y)], [0, 1, 0], [-np.sin(-y), 0, np.cos(-y)]])
    rz = np.array([[np.cos(r), -np.sin(r), 0], [np.sin(r), np.cos(r), 0], [0, 0, 1]])
    return rz @ ry @ rx


def euler_from_rotation(rotation: np.ndarray) -> tuple[float, float, float]:
    """(pitch, yaw, roll) in degrees of a rotation matrix, the inverse of :func:`rotation_from_euler`."""
    m = np.asarray(rotation, dtype=float)
    yaw = -np.degrees(np.arcsin(np.clip(-m[2, 0], -1.0, 1.0)))
    pitch = -np.degrees(np.arctan2(m[2, 1], m[2, 2]))
    roll = np.degrees(np.arctan2(m[1, 0], m[0, 0]))
    return float(pitch), float(yaw), float(roll)


def head_pose(points_px: np.ndarray, width: int, height: int, focal_px: float | None = None) -> HeadPose:
    """The head pose from the landmarks ``points_px`` (shape (13, 2), pixels, in the order of
    :data:`MESH_INDICES`) in an image of ``width`` × ``height`` pixels."""
    import cv2

    n = len(FACE_MODEL)
    image = np.ascontiguousarray(points_px, dtype=np.float64).reshape(n, 1, 2)
    k = camera_matrix(width, height, focal_px)
    dist = np.zeros(4)
    ok, rvec, tvec = cv2.solvePnP(FACE_MODEL, image, k, dist, flags=cv2.SOLVEPNP_SQPNP)
    if not ok:
        raise ValueError("solvePnP found no pose for these landmarks")
    rotation, _ = cv2.Rodrigues(rvec)
    projected, _ = cv2.projectPoints(FACE_MODEL, rvec, tvec, k, dist)
    rms = float(np.sqrt(np.mean(np.sum((projected.reshape(n, 2) - image.reshape(n, 2)) ** 2, axis=1))))
    pitch, yaw, roll = euler_from_rotation(rotation)
    return HeadPose(pitch, yaw, roll, rms)
