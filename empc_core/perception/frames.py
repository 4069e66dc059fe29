"""Camera frames: a colour image, its aligned depth, the intrinsics and the camera's pose.

A :class:`Frame` is what a camera gives a decision: the colour image (H, W, 3) uint8 RGB, the
depth aligned to it (H, W) float [m] (0 or NaN where the sensor has no depth), the intrinsics
of ``sensor_msgs/CameraInfo`` (the 3×3 matrix ``K`` [px]; distortion is assumed removed, as in
the rectified images of a RealSense or the Gen3's vision module), the pose of the camera's
optical frame in the robot's base frame at the frame's time (4×4, from ``/tf``; REP 103 optical
axes: x right, y down, z forward) and the frame's stamp [s, Unix time].

Pixel coordinates on a frame follow the tablet: ``(u, v)`` [px], ``u`` to the right, ``v`` down,
pixel (row i, column j) covers ``[j, j+1) × [i, i+1)``. ``K`` follows ROS and OpenCV, where the
centre of pixel column j is ``u = j``; :mod:`.projection` converts.

:func:`frame_problem` says, in words a person can read, why a frame must not be used: none yet,
too old, taken before the arm's last motion ended, or not an image the run can read.
"""

from __future__ import annotations

import hashlib
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from ..errors import EmpcError

__all__ = ["CameraInfo", "Frame", "Camera", "CameraError", "frame_problem"]


class CameraError(EmpcError):
    """A camera could not start (no connection, a missing library); the message says what to check."""


@dataclass(frozen=True, eq=False)
class CameraInfo:
    """The intrinsics of ``sensor_msgs/CameraInfo``.

    Attributes:
        width, height: image size [px].
        k: (3, 3) camera matrix ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` [px] (the message's ``k``,
            row-major), centre of pixel column j at ``u = j``.
        frame_id: the optical frame the image is in (e.g. ``camera_color_optical_frame``).
    """

    width: int
    height: int
    k: np.ndarray
    frame_id: str = ""

    @classmethod
    def from_message(cls, msg: dict) -> "CameraInfo":
        """From a ``sensor_msgs/CameraInfo`` as rosbridge gives it (``k``, or ROS 1's ``K``)."""
        k = np.asarray(msg.get("k", msg.get("K")), dtype=float).reshape(3, 3)
        header = msg.get("header") or {}
        return cls(int(msg["width"]), int(msg["height"]), k, str(header.get("frame_id", "")))

    @classmethod
    def pinhole(cls, width: int, height: int, fx: float, fy: float, cx: float, cy: float,
                frame_id: str = "") -> "CameraInfo":
        """An ideal pinhole camera of focal lengths ``fx``, ``fy`` and principal point ``cx``, ``cy`` [px]."""
        return cls(int(width), int(height), np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]]), frame_id)


@dataclass(frozen=True, eq=False)
class Frame:
    """One camera frame (see the module docstring).

    Attributes:
        colour: (H, W, 3) uint8 RGB.
        depth: (H, W) float [m] aligned to ``colour``; 0 or NaN where there is no depth.
        info: the intrinsics of the colour image (the depth is aligned to it).
        pose: (4, 4) the optical frame's pose in the robot's base frame [m], at ``stamp``.
        stamp: when the image was taken [s, Unix time].
        source: which camera, in words (for logs).
    """

    colour: np.ndarray
    depth: np.ndarray
    info: CameraInfo
    pose: np.ndarray
    stamp: float
    source: str = "camera"

    @property
    def size(self) -> tuple[int, int]:
        """``(width, height)`` [px]."""
        return int(self.colour.shape[1]), int(self.colour.shape[0])

    def digest(self) -> str:
        """SHA-256 (hex) of the colour and depth bytes: which frame a decision used, for the log."""
        h = hashlib.sha256()
        h.update(np.ascontiguousarray(self.colour, dtype=np.uint8).tobytes())
        h.update(np.ascontiguousarray(self.depth, dtype=np.float32).tobytes())
        return h.hexdigest()

    def record(self) -> dict:
        """What a log keeps of the frame: stamp [s], size [px], digest and source."""
        width, height = self.size
        return {"stamp": float(self.stamp), "width": width, "height": height, "digest": self.digest(),
                "source": self.source}


class Camera(ABC):
    """Where frames come from. :meth:`latest` is called from the session thread when a decision
    needs a frame; a camera that receives frames in a thread of its own keeps the newest only.

    Attributes:
        name: how logs and reasons name the camera.
    """

    name = "camera"

    def begin_run(self) -> None:
        """A run starts: connect here, or raise :class:`CameraError` saying why not."""

    def end_run(self) -> None:
        """The run ended, however it ended."""

    @abstractmethod
    def latest(self) -> Frame | None:
        """The newest frame, or None when there is none yet."""

    def close(self) -> None:
        """Release the connection; idempotent."""


def frame_problem(frame: Frame | None, now: float, max_age_s: float, moved_at: float | None = None,
                  camera: str = "the camera") -> str:
    """Why ``frame`` must not be used at ``now`` [s, Unix time], in words; ``""`` when it may.

    Args:
        frame: the camera's newest frame, or None.
        now: the time of the decision [s].
        max_age_s: the oldest a frame may be [s].
        moved_at: when the arm's last motion ended [s], or None: a frame taken before it shows
            the plate from where the arm was.
        camera: how to name the camera.
    """
    if frame is None:
        return f"no picture from {camera} yet"
    age = now - frame.stamp
    if age > max_age_s:
        return f"the newest picture from {camera} is {age:.1f} s old (the limit is {max_age_s:g} s): is it running?"
    if moved_at is not None and frame.stamp < moved_at:
        return f"the newest picture from {camera} was taken before the arm's last motion ended"
    colour, depth = frame.colour, frame.depth
    if colour.ndim != 3 or colour.shape[2] != 3 or colour.dtype != np.uint8:
        return f"the picture from {camera} is not an RGB image (shape {colour.shape}, {colour.dtype})"
    if depth.shape != colour.shape[:2]:
        return (f"the depth from {camera} is not aligned to its colour image (depth {depth.shape[1]}x{depth.shape[0]}, "
                f"colour {colour.shape[1]}x{colour.shape[0]})")
    if (frame.info.width, frame.info.height) != frame.size:
        return (f"the camera info of {camera} is for {frame.info.width}x{frame.info.height} images, "
                f"the picture is {frame.size[0]}x{frame.size[1]}")
    return ""
