"""The fake robot's camera: a :class:`~.fake_camera.FakeCamera` published through the fake robot
(:mod:`empc_core.rehearse.fake_robot`) as a ROS 2 camera would publish it over rosbridge.

Every ``1 / rate_hz`` [s] it renders the scene from the camera's pose (a callable: the arm's
forward kinematics at the fake robot's joint positions, or a fixed pose) and publishes, stamped
with the render's time: the colour as ``sensor_msgs/msg/CompressedImage`` (PNG, lossless, so
tests can compare pixels), the aligned depth as ``sensor_msgs/msg/Image`` 16UC1 [mm], the
``sensor_msgs/msg/CameraInfo``, and the camera's pose on ``/tf`` (one transform, base frame to
the camera's optical frame; a real robot publishes its whole chain). Topic and frame names are
the ``realsense`` preset's by default. :meth:`FakeCameraPublisher.stop_publishing` rehearses a
camera that stops; ``depth_encoding`` another encoding, to rehearse one the run cannot read.

:meth:`FakeCameraPublisher.on_arm` is the fake robot's wrist camera: the camera's pose is the
forward kinematics of the arm's camera frame (the Gen3 vision module's ``camera_color_frame``,
taken as an optical frame: z along the tool, as the module looks) at the fake robot's joint
positions when each frame is drawn, so the picture follows the arm as it moves, and the
``gen3_vision`` preset's names are used. A frame's stamp is when it was drawn; its pose, where
the arm was when the drawing began (a frame takes 0.1-2 s to draw on a loaded machine: an arm
moving meanwhile has moved on), and ``/tf`` carries that pose at that stamp, so the picture and
its pose agree.
"""

from __future__ import annotations

import base64
import threading
import time
from typing import Any, Callable

import numpy as np

from .fake_camera import FakeCamera, FakeCameraOptions
from .ros2_camera import PRESETS

__all__ = ["FakeCameraPublisher", "transform_msg", "header", "arm_camera_pose"]


def header(stamp: float, frame_id: str) -> dict[str, Any]:
    return {"stamp": {"sec": int(stamp), "nanosec": int(round((stamp % 1.0) * 1e9)) % 1_000_000_000},
            "frame_id": frame_id}


def _quaternion(r: np.ndarray) -> dict[str, float]:
    """A rotation matrix (3, 3) as a unit quaternion (x, y, z, w)."""
    t = np.trace(r)
    if t > 0:
        s = 2.0 * np.sqrt(t + 1.0)
        w, x, y, z = 0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k])
        q = np.zeros(3)
        q[i] = 0.25 * s
        q[j] = (r[j, i] + r[i, j]) / s
        q[k] = (r[k, i] + r[i, k]) / s
        w = (r[k, j] - r[j, k]) / s
        x, y, z = q
    return {"x": float(x), "y": float(y), "z": float(z), "w": float(w)}


def transform_msg(pose: np.ndarray, parent: str, child: str, stamp: float) -> dict[str, Any]:
    """A ``tf2_msgs/msg/TFMessage`` with the one transform ``parent`` → ``child`` (``pose`` (4, 4))."""
    t = pose[:3, 3]
    return {"transforms": [{"header": header(stamp, parent), "child_frame_id": child,
                            "transform": {"translation": {"x": float(t[0]), "y": float(t[1]), "z": float(t[2])},
                                          "rotation": _quaternion(pose[:3, :3])}}]}


def arm_camera_pose(chain: Any, positions: Callable[[], Any],
                    frame: str = "camera_color_frame") -> Callable[[], np.ndarray]:
    """The pose (4, 4) in the chain's base frame of its camera frame ``frame`` at the joint
    positions ``positions()`` (n,) [rad], read at each call: a wrist camera's pose as the arm moves."""
    chain.fk(np.zeros(chain.dof), frame)  # (an unknown frame is refused here, not at the first picture)

    def pose() -> np.ndarray:
        return chain.fk(np.asarray(positions(), dtype=float), frame)

    return pose


class FakeCameraPublisher:
    """Publishes ``camera``'s frames through ``robot`` (a serving :class:`~empc_core.rehearse.fake_robot.FakeRobot`).

    Attributes:
        published: frames published so far.
        last: the :class:`~.fake_camera.Rendered` last published (its truth, for tests).
    """

    def __init__(self, robot: Any, camera: FakeCamera, rate_hz: float = 5.0, preset: str = "realsense",
                 base_frame: str = "base_link", depth_encoding: str = "16UC1"):
        names = PRESETS[preset]
        self.robot, self.camera, self.rate_hz = robot, camera, float(rate_hz)
        self.colour_topic, self.depth_topic = names["colour_topic"], names["depth_topic"]
        self.info_topic, self.camera_frame, self.base_frame = names["info_topic"], names["camera_frame"], base_frame
        self.depth_encoding = depth_encoding
        self.published = 0
        self.last = None
        self.publishing = True
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @classmethod
    def on_arm(cls, robot: Any, scene: Any, frame: str = "camera_color_frame", rate_hz: float = 5.0,
               options: FakeCameraOptions | None = None, **kwargs: Any) -> "FakeCameraPublisher":
        """The wrist camera of ``robot`` (a :class:`~empc_core.rehearse.fake_robot.FakeRobot`) looking
        at ``scene``: rendered from its chain's ``frame`` at its joint positions (module docstring),
        published under the ``gen3_vision`` preset's names (``preset`` in ``kwargs`` for others)."""
        camera = FakeCamera(scene, arm_camera_pose(robot.chain, lambda: robot.positions, frame),
                            options or FakeCameraOptions(frame_id=frame))
        kwargs.setdefault("preset", "gen3_vision")
        return cls(robot, camera, rate_hz, **kwargs)

    def start(self) -> None:
        if self._thread is None:
            self._thread = threading.Thread(target=self._loop, name="empc-fake-camera", daemon=True)
            self._thread.start()

    def stop_publishing(self, stopped: bool = True) -> None:
        """Stop (or resume) publishing: the camera has stopped."""
        self.publishing = not stopped

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5)

    def _loop(self) -> None:
        while not self._stop.wait(1.0 / self.rate_hz):
            if self.publishing:
                self.publish_once()

    def publish_once(self) -> None:
        """Render and publish one frame now."""
        import cv2

        shot = self.camera.capture()
        f = shot.frame
        stamp, (w, h) = f.stamp, f.size
        ok, png = cv2.imencode(".png", np.ascontiguousarray(f.colour[:, :, ::-1]))
        colour = {"header": header(stamp, self.camera_frame), "format": "png",
                  "data": base64.b64encode(png.tobytes()).decode("ascii")}
        millimetres = np.round(np.nan_to_num(f.depth) * 1000.0).astype("<u2")
        depth = {"header": header(stamp, self.camera_frame), "height": h, "width": w, "encoding": self.depth_encoding,
                 "is_bigendian": 0, "step": 2 * w, "data": base64.b64encode(millimetres.tobytes()).decode("ascii")}
        k = f.info.k
        info = {"header": header(stamp, self.camera_frame), "height": h, "width": w, "distortion_model": "plumb_bob",
                "d": [0.0] * 5, "k": [float(x) for x in k.ravel()], "r": [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0],
                "p": [float(k[0, 0]), 0.0, float(k[0, 2]), 0.0, 0.0, float(k[1, 1]), float(k[1, 2]), 0.0,
                      0.0, 0.0, 1.0, 0.0]}
        self.robot.publish("/tf", transform_msg(f.pose, self.base_frame, self.camera_frame, stamp))
        self.robot.publish(self.info_topic, info)
        self.robot.publish(self.depth_topic, depth)
        self.robot.publish(self.colour_topic, colour)
        self.last = shot
        self.published += 1
