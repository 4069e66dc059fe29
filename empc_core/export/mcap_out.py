"""Messages into an MCAP file with JSON channels, each described by its JSON Schema (the form
Foxglove reads as is). Needs the optional ``export`` extra (``mcap``)."""

from __future__ import annotations

import base64
import json
from typing import IO, Any

from ..errors import EmpcError
from . import schemas
from .messages import ImageData, JointSample, Message

__all__ = ["McapSink", "message_json", "dumps", "PROFILE"]

PROFILE = ""  # JSON channels need no MCAP profile (the ros2 profile is for CDR)


def _stamp(time_ns: int, nano: str) -> dict[str, int]:
    return {"sec": time_ns // 1_000_000_000, nano: time_ns % 1_000_000_000}


def message_json(message: Message) -> dict[str, Any]:
    """The JSON object ``message`` is written as."""
    data = message.data
    if message.kind in ("event", "engagement", "workload"):
        return data
    if message.kind == "joint_state":
        assert isinstance(data, JointSample)
        return {"header": {"stamp": _stamp(message.time_ns, "nanosec"), "frame_id": ""},
                "name": list(data.names), "position": list(data.positions), "velocity": [], "effort": []}
    if message.kind == "transforms":
        stamp = _stamp(message.time_ns, "nsec")  # (written by _transforms_text; this is its meaning)
        return {"transforms": [{"timestamp": stamp, "parent_frame_id": t.parent, "child_frame_id": t.child,
                                "translation": dict(zip("xyz", t.translation)),
                                "rotation": dict(zip("xyzw", t.rotation))} for t in data]}
    if message.kind == "image":
        assert isinstance(data, ImageData)
        return {"timestamp": _stamp(message.time_ns, "nsec"), "frame_id": data.frame_id,
                "data": base64.b64encode(data.data).decode("ascii"), "format": data.format}
    raise ValueError(f"unknown message kind {message.kind!r}")


def _name(text: str, _cache: dict[str, str] = {}) -> str:
    quoted = _cache.get(text)
    if quoted is None:
        quoted = _cache[text] = json.dumps(text, ensure_ascii=False)
    return quoted


def _transforms_text(message: Message) -> str:
    """:func:`message_json` of a transforms message as compact JSON, written directly (the bulk
    of a session's messages; ``float.__repr__`` is what the json module writes for a float, and
    the frames come from finite joint positions only)."""
    sec, nsec = divmod(message.time_ns, 1_000_000_000)
    stamp = f'{{"sec":{sec},"nsec":{nsec}}}'
    parts = []
    for parent, child, (x, y, z), (qx, qy, qz, qw) in message.data:
        parts.append(f'{{"timestamp":{stamp},"parent_frame_id":{_name(parent)},"child_frame_id":{_name(child)},'
                     f'"translation":{{"x":{x!r},"y":{y!r},"z":{z!r}}},'
                     f'"rotation":{{"x":{qx!r},"y":{qy!r},"z":{qz!r},"w":{qw!r}}}}}')
    return '{"transforms":[' + ",".join(parts) + "]}"


def _finite(value: Any) -> Any:
    if isinstance(value, float):
        return value if value == value and value not in (float("inf"), float("-inf")) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    return value


def dumps(value: Any) -> str:
    """Compact JSON; a NaN or infinity (which JSON has not, and the log may hold) becomes null."""
    try:
        return json.dumps(value, ensure_ascii=False, separators=(",", ":"), allow_nan=False)
    except ValueError:
        return json.dumps(_finite(value), ensure_ascii=False, separators=(",", ":"), allow_nan=False)


def _schema_of(message: Message) -> tuple[str, dict[str, Any]]:
    kind = message.kind
    if kind == "event":
        return schemas.event_schema(str(message.data["event"]))
    fixed = {"engagement": schemas.ENGAGEMENT_SCHEMA, "workload": schemas.WORKLOAD_SCHEMA,
             "joint_state": schemas.JOINT_STATE_SCHEMA, "transforms": schemas.FRAME_TRANSFORMS_SCHEMA,
             "image": schemas.COMPRESSED_IMAGE_SCHEMA}[kind]
    return fixed["title"], fixed


class McapSink:
    """Writes messages to ``stream`` (a binary file open for writing): one channel per topic,
    registered with its schema at its first message.

    ``metadata`` (``name → {key: value}``, strings) is written when the file is finished;
    :meth:`flush` ends the chunk under way so that everything so far is on disk (a live
    recording flushes at every step)."""

    def __init__(self, stream: IO[bytes], chunk_size: int = 1024 * 1024):
        try:
            from mcap.writer import CompressionType, Writer
        except ImportError:
            raise EmpcError("MCAP export needs the mcap library: pip install 'empc[export]'") from None
        self._writer = Writer(stream, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile=PROFILE, library="empc")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence: dict[int, int] = {}
        self._stream = stream

    def write(self, message: Message) -> None:
        channel = self._channels.get(message.topic)
        if channel is None:
            name, schema = _schema_of(message)
            schema_id = self._schemas.get(name)
            if schema_id is None:
                schema_id = self._schemas[name] = self._writer.register_schema(
                    name=name, encoding="jsonschema", data=json.dumps(schema, sort_keys=True).encode("utf-8"))
            channel = self._channels[message.topic] = self._writer.register_channel(
                topic=message.topic, message_encoding="json", schema_id=schema_id)
        sequence = self._sequence.get(channel, 0)
        self._sequence[channel] = sequence + 1
        payload = _transforms_text(message) if message.kind == "transforms" else dumps(message_json(message))
        self._writer.add_message(channel_id=channel, log_time=message.time_ns, publish_time=message.time_ns,
                                 data=payload.encode("utf-8"), sequence=sequence)

    def flush(self) -> None:
        self._writer.flush()

    def finish(self, metadata: dict[str, dict[str, str]] | None = None) -> None:
        for name, values in (metadata or {}).items():
            self._writer.add_metadata(name, {str(k): str(v) for k, v in values.items()})
        self._writer.finish()
