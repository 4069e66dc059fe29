"""The ``ros2`` camera: a ROS 2 camera through rosbridge (roslibpy ≥ 2.1, the ``ros`` extra).

It subscribes to the colour image (``sensor_msgs/msg/CompressedImage``, JPEG or PNG, or a raw
``sensor_msgs/msg/Image`` rgb8/bgr8), the depth aligned to it (``sensor_msgs/msg/Image`` 16UC1
[mm] or 32FC1 [m], or image_transport's ``compressedDepth``), the colour camera's
``sensor_msgs/msg/CameraInfo`` and ``/tf`` + ``/tf_static`` (``tf2_msgs/msg/TFMessage``), and
keeps the newest colour and depth only. :meth:`Ros2Camera.latest` pairs them (stamps within
``max_pair_gap_s``) with the camera's pose in ``base_frame`` at the colour image's stamp.

The rate is bounded at rosbridge: every image topic is subscribed with ``throttle_rate`` (at
most one message per ``throttle_ms``) and ``queue_length`` 1, so a frame the run has no time
for is dropped at the bridge, never queued. rosbridge's binary transport (CBOR) would cut the
size further, but roslibpy 2.x refuses binary WebSocket messages, so the images travel as JSON
(base64 data): a 640×480 16UC1 depth image is ~820 kB per message; ``compressedDepth`` (PNG) is
several times smaller.

Presets give the topic and frame names of two wrist cameras (``preset:``; any name may be given
on its own):

* ``gen3_vision``: Kinova's ros2_kortex_vision (``kinova_vision.launch.py depth_registration:=true``):
  ``/camera/color/image_raw/compressed``, ``/camera/depth_registered/image_rect``,
  ``/camera/color/camera_info``; the images are in ``camera_color_frame``.
* ``realsense``: realsense-ros 4.x (``rs_launch.py align_depth.enable:=true``):
  ``/camera/camera/color/image_raw/compressed``, ``/camera/camera/aligned_depth_to_color/image_raw``,
  ``/camera/camera/color/camera_info``; frame ``camera_color_optical_frame``.

What cannot be read (no message yet, a wrong encoding, no pose of the camera) is kept as
:attr:`Ros2Camera.problem`, in words; a frame too old or from before a motion is the caller's
check (:func:`~.frames.frame_problem`).
"""

from __future__ import annotations

import base64
import logging
import struct
import threading
import time
from typing import Any
from urllib.parse import urlparse

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from .frames import Camera, CameraError, CameraInfo, Frame

__all__ = ["PRESETS", "Ros2CameraOptions", "Ros2Camera", "decode_colour", "decode_depth", "TfBuffer", "stamp_s"]

log = logging.getLogger(__name__)

PRESETS: dict[str, dict[str, str]] = {
    "gen3_vision": {
        "colour_topic": "/camera/color/image_raw/compressed",
        "colour_type": "sensor_msgs/msg/CompressedImage",
        "depth_topic": "/camera/depth_registered/image_rect",
        "depth_type": "sensor_msgs/msg/Image",
        "info_topic": "/camera/color/camera_info",
        "camera_frame": "camera_color_frame",
    },
    "realsense": {
        "colour_topic": "/camera/camera/color/image_raw/compressed",
        "colour_type": "sensor_msgs/msg/CompressedImage",
        "depth_topic": "/camera/camera/aligned_depth_to_color/image_raw",
        "depth_type": "sensor_msgs/msg/Image",
        "info_topic": "/camera/camera/color/camera_info",
        "camera_frame": "camera_color_optical_frame",
    },
}
_TYPES = ("sensor_msgs/msg/CompressedImage", "sensor_msgs/msg/Image")


class Ros2CameraOptions(BaseModel):
    """Options of the ``ros2`` camera (docs/perception.md)."""

    model_config = ConfigDict(extra="forbid")

    url: str = Field("ws://127.0.0.1:9090", description="rosbridge's WebSocket address")
    preset: str | None = Field("gen3_vision", description=f"topic and frame names of {sorted(PRESETS)} (none: give all)")
    colour_topic: str | None = None
    colour_type: str | None = None
    depth_topic: str | None = None
    depth_type: str | None = None
    info_topic: str | None = None
    camera_frame: str | None = Field(None, description="the images' optical frame (x right, y down, z forward)")
    base_frame: str = Field("base_link", description="the robot's base frame, where drawn points go")
    throttle_ms: int = Field(200, ge=0, le=60_000, description="at most one image per this many ms from rosbridge")
    max_pair_gap_s: float = Field(0.1, gt=0, description="largest stamp difference of a colour and a depth image paired")
    tf_tolerance_s: float = Field(0.1, gt=0, description="largest gap between the image and the pose used for it [s]")
    connect_timeout_s: float = Field(10.0, gt=0)

    @field_validator("url")
    @classmethod
    def _websocket(cls, url: str) -> str:
        parsed = urlparse(url)
        if parsed.scheme not in ("ws", "wss") or not parsed.hostname:
            raise ValueError("url must be a WebSocket address, ws://HOST:PORT or wss://HOST:PORT")
        return url

    @model_validator(mode="after")
    def _names(self) -> "Ros2CameraOptions":
        if self.preset is not None and self.preset not in PRESETS:
            raise ValueError(f"preset {self.preset!r} is not one of {sorted(PRESETS)} (or none, giving every name)")
        for key, value in (PRESETS.get(self.preset or "", {})).items():
            if getattr(self, key) is None:
                object.__setattr__(self, key, value)
        missing = [k for k in ("colour_topic", "colour_type", "depth_topic", "depth_type", "info_topic", "camera_frame")
                   if getattr(self, k) is None]
        if missing:
            raise ValueError(f"without a preset give {', '.join(missing)}")
        for key in ("colour_type", "depth_type"):
            if getattr(self, key) not in _TYPES:
                raise ValueError(f"{key} must be one of {list(_TYPES)}, got {getattr(self, key)!r}")
        return self


def stamp_s(header: dict | None) -> float:
    """A ``std_msgs/Header``'s stamp [s] (``sec``/``nanosec``, or ROS 1's ``secs``/``nsecs``)."""
    stamp = (header or {}).get("stamp") or {}
    return float(stamp.get("sec", stamp.get("secs", 0))) + 1e-9 * float(stamp.get("nanosec", stamp.get("nsecs", 0)))


def _bytes(data: Any) -> bytes:
    """A ``uint8[]`` as rosbridge sends it in JSON (base64), or a list of ints."""
    if isinstance(data, str):
        return base64.b64decode(data)
    return bytes(bytearray(data or []))


def decode_colour(msg: dict, kind: str) -> np.ndarray:
    """A colour message as (H, W, 3) uint8 RGB; ``ValueError`` saying why it cannot be read."""
    import cv2

    if kind == "sensor_msgs/msg/CompressedImage":
        buffer = np.frombuffer(_bytes(msg.get("data")), np.uint8)
        image = cv2.imdecode(buffer, cv2.IMREAD_COLOR) if buffer.size else None
        if image is None:
            raise ValueError(f"the colour image (format {msg.get('format')!r}) is not a JPEG or PNG")
        return np.ascontiguousarray(image[:, :, ::-1])
    encoding = str(msg.get("encoding"))
    if encoding not in ("rgb8", "bgr8"):
        raise ValueError(f"the colour image's encoding is {encoding!r}; rgb8 or bgr8 is needed")
    h, w, step = int(msg["height"]), int(msg["width"]), int(msg.get("step", 3 * int(msg["width"])))
    raw = np.frombuffer(_bytes(msg.get("data")), np.uint8)
    if raw.size < h * step:
        raise ValueError(f"the colour image has {raw.size} bytes, {h * step} are needed for {w}x{h}")
    image = raw[: h * step].reshape(h, step)[:, : 3 * w].reshape(h, w, 3)
    return np.ascontiguousarray(image if encoding == "rgb8" else image[:, :, ::-1])


def decode_depth(msg: dict, kind: str) -> np.ndarray:
    """A depth message as (H, W) float32 [m] (0 where there is none); ``ValueError`` saying why not."""
    import cv2

    if kind == "sensor_msgs/msg/CompressedImage":
        fmt = str(msg.get("format", ""))
        if "compressedDepth" not in fmt:
            raise ValueError(f"the depth image's format is {fmt!r}; a compressedDepth image is needed")
        raw = _bytes(msg.get("data"))
        # image_transport's compressedDepth: a 12-byte header (int32 format, float32 quantization a, b), then PNG
        _, quant_a, quant_b = struct.unpack("<iff", raw[:12])
        image = cv2.imdecode(np.frombuffer(raw[12:], np.uint8), cv2.IMREAD_UNCHANGED)
        if image is None:
            raise ValueError("the compressedDepth image is not a PNG")
        if fmt.startswith("16UC1"):
            return image.astype(np.float32) / 1000.0
        if fmt.startswith("32FC1"):
            value = image.astype(np.float32)
            with np.errstate(divide="ignore"):
                depth = np.where(value > 0, quant_a / (value - quant_b), 0.0)
            return depth.astype(np.float32)
        raise ValueError(f"the compressedDepth image's format is {fmt!r}; 16UC1 or 32FC1 is needed")
    encoding = str(msg.get("encoding"))
    h, w = int(msg["height"]), int(msg["width"])
    raw = _bytes(msg.get("data"))
    order = ">" if msg.get("is_bigendian") else "<"
    if encoding in ("16UC1", "mono16"):
        values = np.frombuffer(raw, np.dtype(order + "u2"))
        scale = 0.001
    elif encoding == "32FC1":
        values = np.frombuffer(raw, np.dtype(order + "f4"))
        scale = 1.0
    else:
        raise ValueError(f"the depth image's encoding is {encoding!r}; 16UC1 [mm] or 32FC1 [m] is needed")
    if values.size < h * w:
        raise ValueError(f"the depth image has {values.size} values, {w * h} are needed for {w}x{h}")
    depth = values[: h * w].reshape(h, w).astype(np.float32) * scale
    return np.where(np.isfinite(depth), depth, 0.0).astype(np.float32)


def _matrix(transform: dict) -> np.ndarray:
    t, q = transform.get("translation", {}), transform.get("rotation", {})
    x, y, z, w = (float(q.get(k, 0.0)) for k in ("x", "y", "z", "w"))
    n = x * x + y * y + z * z + w * w
    s = 2.0 / n if n > 0 else 0.0
    m = np.eye(4)
    m[:3, :3] = [[1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
                 [s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)],
                 [s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)]]
    m[:3, 3] = [float(t.get(k, 0.0)) for k in ("x", "y", "z")]
    return m


class TfBuffer:
    """The transforms of ``/tf`` (the last ``keep`` per frame, with stamps) and ``/tf_static``."""

    def __init__(self, keep: int = 200):
        self.keep = keep
        self._static: dict[str, tuple[str, np.ndarray]] = {}
        self._dynamic: dict[str, list[tuple[float, str, np.ndarray]]] = {}
        self._lock = threading.Lock()

    def add(self, msg: dict, static: bool) -> None:
        """A ``tf2_msgs/msg/TFMessage``."""
        with self._lock:
            for tf in msg.get("transforms", []):
                child, parent = str(tf.get("child_frame_id", "")).lstrip("/"), str(
                    (tf.get("header") or {}).get("frame_id", "")).lstrip("/")
                m = _matrix(tf.get("transform", {}))
                if static:
                    self._static[child] = (parent, m)
                else:
                    entries = self._dynamic.setdefault(child, [])
                    entries.append((stamp_s(tf.get("header")), parent, m))
                    del entries[:-self.keep]

    def lookup(self, base: str, frame: str, at: float, tolerance: float) -> tuple[np.ndarray | None, str]:
        """``frame``'s pose in ``base`` (4, 4) at time ``at`` [s] (each moving link's transform
        nearest in time, within ``tolerance``), or None and why not."""
        pose, here = np.eye(4), frame
        with self._lock:
            for _ in range(64):
                if here == base:
                    return pose, ""
                if here in self._static:
                    parent, m = self._static[here]
                elif here in self._dynamic:
                    stamp, parent, m = min(self._dynamic[here], key=lambda e: abs(e[0] - at))
                    if abs(stamp - at) > tolerance:
                        return None, (f"no pose of {here} within {tolerance:g} s of the picture's time on /tf "
                                      f"(nearest {abs(stamp - at):.2f} s away)")
                else:
                    return None, f"/tf does not connect {frame} to {base} (nothing gives the parent of {here})"
                pose, here = m @ pose, parent
        return None, f"/tf has a loop above {frame}"


class Ros2Camera(Camera):
    """The ``ros2`` camera (see the module).

    Attributes:
        problem: why there is no frame now, in words ("" when there is one).
        received: messages received per topic.
    """

    name = "the robot's camera"

    def __init__(self, options: Ros2CameraOptions | None = None):
        self.options = options or Ros2CameraOptions()
        self.problem = "not connected yet"
        self.received: dict[str, int] = {}
        self.tf = TfBuffer()
        self._ros: Any = None
        self._topics: list[Any] = []
        self._lock = threading.Lock()
        self._colour: tuple[float, np.ndarray] | None = None
        self._depth: tuple[float, np.ndarray] | None = None
        self._info: CameraInfo | None = None
        self._frame: Frame | None = None

    def begin_run(self) -> None:
        if self._ros is None:
            self._connect()

    def _connect(self) -> None:
        try:
            import roslibpy
        except ImportError:
            raise CameraError("the ros2 camera needs roslibpy: pip install 'empc[ros]'") from None
        o = self.options
        url = urlparse(o.url)
        ros = roslibpy.Ros(url.hostname, url.port or 80, is_secure=url.scheme == "wss", transport="asyncio")
        try:
            ros.run(timeout=o.connect_timeout_s)
        except Exception:
            ros.factory._stop = True  # roslibpy keeps retrying otherwise (no public way to stop it)
            raise CameraError(f"cannot reach rosbridge at {o.url} within {o.connect_timeout_s:g} s for the camera: is "
                              "rosbridge_server running there (with the camera's driver), or the fake robot with its camera "
                              "(empc_core.perception.fake_camera_node) to rehearse?") from None
        self._ros = ros
        self.problem = "no picture from the camera yet"
        subscriptions = [
            (o.colour_topic, o.colour_type, self._on_colour, o.throttle_ms),
            (o.depth_topic, o.depth_type, self._on_depth, o.throttle_ms),
            (o.info_topic, "sensor_msgs/msg/CameraInfo", self._on_info, 1000),
            ("/tf", "tf2_msgs/msg/TFMessage", lambda m: self._on_tf(m, False), 0),
            ("/tf_static", "tf2_msgs/msg/TFMessage", lambda m: self._on_tf(m, True), 0),
        ]
        for name, kind, callback, throttle in subscriptions:
            topic = roslibpy.Topic(ros, name, kind, throttle_rate=throttle, queue_length=1)
            topic.subscribe(lambda msg, _cb=callback, _name=name: self._count(_name, _cb, msg))
            self._topics.append(topic)

    def _count(self, name: str, callback: Any, msg: dict) -> None:
        self.received[name] = self.received.get(name, 0) + 1
        try:
            callback(msg)
        except (ValueError, KeyError, TypeError, struct.error) as exc:
            self.problem = f"cannot read {name}: {exc}"
            log.warning("ros2 camera: %s", self.problem)

    # -- topics (roslibpy's thread) ----------------------------------------------------------

    def _on_colour(self, msg: dict) -> None:
        image = decode_colour(msg, self.options.colour_type)
        with self._lock:
            self._colour = (stamp_s(msg.get("header")), image)
            self._frame = None

    def _on_depth(self, msg: dict) -> None:
        depth = decode_depth(msg, self.options.depth_type)
        with self._lock:
            self._depth = (stamp_s(msg.get("header")), depth)
            self._frame = None

    def _on_info(self, msg: dict) -> None:
        self._info = CameraInfo.from_message(msg)

    def _on_tf(self, msg: dict, static: bool) -> None:
        self.tf.add(msg, static)

    # -- frames (the session's thread) -------------------------------------------------------

    def latest(self) -> Frame | None:
        o = self.options
        with self._lock:
            colour, depth, info, cached = self._colour, self._depth, self._info, self._frame
        if cached is not None:
            return cached
        if colour is None or depth is None or info is None:
            waiting = [n for n, v in ((o.colour_topic, colour), (o.depth_topic, depth), (o.info_topic, info)) if v is None]
            if self._ros is not None and not self.problem.startswith("cannot read"):
                self.problem = f"no picture from the camera yet (nothing on {', '.join(waiting)})"
            return None
        if abs(colour[0] - depth[0]) > o.max_pair_gap_s:
            self.problem = (f"the newest colour and depth images are {abs(colour[0] - depth[0]):.2f} s apart "
                            f"(at most {o.max_pair_gap_s:g} s)")
            return None
        if depth[1].shape != colour[1].shape[:2]:
            self.problem = (f"the depth on {o.depth_topic} ({depth[1].shape[1]}x{depth[1].shape[0]}) is not aligned "
                            f"to the colour image ({colour[1].shape[1]}x{colour[1].shape[0]}): use the aligned depth topic")
            return None
        pose, why = self.tf.lookup(o.base_frame, o.camera_frame, colour[0], o.tf_tolerance_s)
        if pose is None:
            self.problem = why
            return None
        frame = Frame(colour[1], depth[1], info, pose, colour[0], f"ros2 camera {o.colour_topic}")
        with self._lock:
            if self._colour is colour and self._depth is depth:
                self._frame = frame
        self.problem = ""
        return frame

    def end_run(self) -> None:
        """The run ended: unsubscribe and disconnect (:meth:`close`); the next run connects again."""
        self.close()

    def close(self) -> None:
        """Unsubscribe from every topic, then disconnect; idempotent. Nothing is read after it
        returns: roslibpy calls a topic's subscribers holding its emitter's lock, and
        unsubscribing takes that lock, so a message being read is read first
        (``roslibpy/event_emitter.py``). (An image still being decoded in roslibpy's daemon thread
        when the interpreter exits aborts the process: "terminate called without an active
        exception", OpenCV's C++ frames meeting the thread's exit.) The connection is closed
        even when a Ctrl-C interrupts the unsubscribing."""
        ros, topics = self._ros, self._topics
        if ros is None:
            return
        try:
            while topics:
                try:
                    topics.pop().unsubscribe()
                except Exception:  # the link already gone
                    pass
        finally:
            self._ros, self._topics = None, []  # (what was left subscribed goes with the connection)
            ros.factory._stop = True  # (roslibpy would reconnect otherwise: no public way to stop it)
            try:
                ros.close(timeout=2)
            except Exception:  # already gone
                pass
            with self._lock:
                self._colour = self._depth = self._frame = None
            self.problem = "not connected (the run ended)"
