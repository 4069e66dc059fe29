"""Messages into a rosbag2 folder (MCAP storage, CDR) with ROS 2's standard types, written by
``rosbags`` (the optional ``rosbag2`` extra).

==========================================  ===============================
topic                                       type
==========================================  ===============================
``/events/<event>``                         ``std_msgs/msg/String`` (the event as JSON, with its session)
``/engagement/g_t``, ``/engagement/g_des``,  ``std_msgs/msg/Float64``
``/engagement/estimate`` (``_sd``, ``_lo``,
``_hi``), ``/workload/w_t``,
``/workload/tau_w``
``/arm/joint_states``                       ``sensor_msgs/msg/JointState``
``/tf``                                     ``tf2_msgs/msg/TFMessage``
``/query/image``, ``/query/context``,       ``sensor_msgs/msg/CompressedImage``
``/answer/marks``, ``/camera/image``
==========================================  ===============================
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..errors import EmpcError
from .mcap_out import dumps
from .messages import ImageData, JointSample, Message

__all__ = ["Rosbag2Sink", "ROSBAG2_VERSION", "NUMBER_TOPICS"]

ROSBAG2_VERSION = 8  # the rosbag2 metadata version written (ROS 2 Jazzy's)

# kind -> {field of the JSON message: Float64 topic}
NUMBER_TOPICS = {
    "engagement": {"g_t": "/engagement/g_t", "g_des": "/engagement/g_des", "estimate": "/engagement/estimate",
                   "estimate_sd": "/engagement/estimate_sd", "estimate_lo": "/engagement/estimate_lo",
                   "estimate_hi": "/engagement/estimate_hi"},
    "workload": {"w_t": "/workload/w_t", "tau_w": "/workload/tau_w"},
}

_TYPES = {"event": "std_msgs/msg/String", "joint_state": "sensor_msgs/msg/JointState",
          "transforms": "tf2_msgs/msg/TFMessage", "image": "sensor_msgs/msg/CompressedImage"}


class Rosbag2Sink:
    """Writes messages into a new rosbag2 folder at ``path`` (which must not exist)."""

    def __init__(self, path: Path):
        try:
            from rosbags.rosbag2 import StoragePlugin, Writer
            from rosbags.typesys import Stores, get_typestore
        except ImportError:
            raise EmpcError("rosbag2 export needs the rosbags library: pip install 'empc[rosbag2]'") from None
        self._store = get_typestore(Stores.ROS2_JAZZY)
        self._writer = Writer(path, version=ROSBAG2_VERSION, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self._connections: dict[str, Any] = {}
        t = self._store.types
        self._String, self._Float64 = t["std_msgs/msg/String"], t["std_msgs/msg/Float64"]
        self._JointState, self._Image = t["sensor_msgs/msg/JointState"], t["sensor_msgs/msg/CompressedImage"]
        self._TF, self._Stamped = t["tf2_msgs/msg/TFMessage"], t["geometry_msgs/msg/TransformStamped"]
        self._Transform, self._Vector3 = t["geometry_msgs/msg/Transform"], t["geometry_msgs/msg/Vector3"]
        self._Quaternion, self._Header = t["geometry_msgs/msg/Quaternion"], t["std_msgs/msg/Header"]
        self._Time = t["builtin_interfaces/msg/Time"]

    def _write(self, topic: str, msgtype: str, msg: Any, time_ns: int) -> None:
        connection = self._connections.get(topic)
        if connection is None:
            connection = self._connections[topic] = self._writer.add_connection(topic, msgtype, typestore=self._store)
        self._writer.write(connection, time_ns, self._store.serialize_cdr(msg, msgtype))

    def _header(self, time_ns: int, frame_id: str = "") -> Any:
        return self._Header(stamp=self._Time(sec=time_ns // 1_000_000_000, nanosec=time_ns % 1_000_000_000),
                            frame_id=frame_id)

    def write(self, message: Message) -> None:
        kind, data, when = message.kind, message.data, message.time_ns
        if kind in NUMBER_TOPICS:
            for field, topic in NUMBER_TOPICS[kind].items():
                if field in data:
                    self._write(topic, "std_msgs/msg/Float64", self._Float64(data=float(data[field])), when)
        elif kind == "event":
            self._write(message.topic, _TYPES[kind], self._String(data=dumps(data)), when)
        elif kind == "joint_state":
            assert isinstance(data, JointSample)
            empty = np.zeros(0, dtype=np.float64)
            self._write(message.topic, _TYPES[kind], self._JointState(
                header=self._header(when), name=list(data.names), position=np.array(data.positions, dtype=np.float64),
                velocity=empty, effort=empty), when)
        elif kind == "transforms":
            stamped = [self._Stamped(header=self._header(when, t.parent), child_frame_id=t.child,
                                     transform=self._Transform(translation=self._Vector3(*t.translation),
                                                               rotation=self._Quaternion(*t.rotation)))
                       for t in data]
            self._write(message.topic, _TYPES[kind], self._TF(transforms=stamped), when)
        elif kind == "image":
            assert isinstance(data, ImageData)
            self._write(message.topic, _TYPES[kind], self._Image(
                header=self._header(when, data.frame_id), format=data.format,
                data=np.frombuffer(data.data, dtype=np.uint8)), when)
        else:
            raise ValueError(f"unknown message kind {kind!r}")

    def flush(self) -> None:  # rosbags writes as it goes; the folder is whole only once closed
        pass

    def finish(self, metadata: dict[str, dict[str, str]] | None = None) -> None:
        for name, values in (metadata or {}).items():
            for key, value in values.items():
                self._writer.set_custom_data(f"{name}.{key}", str(value))
        self._writer.close()
