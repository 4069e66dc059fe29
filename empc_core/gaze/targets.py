"""The task's targets (robot, plate, tablet) from a calibration, not from a 3-D scene model.

The person looks at each target in turn for a few seconds; the head poses of those frames make
the target a *direction* (their mean yaw and pitch) and an *angular radius*: ``spread`` times the
95th percentile of the frames' angles from that direction, at least ``min_radius_deg``. A frame
hits the nearest target (by the angle between head directions) within that target's radius,
else it is "no hit" (:data:`NO_HIT`); a frame without a face is :data:`NO_FACE`.

A head direction is the unit vector the face points along, from yaw and pitch [deg]:
``d = (sin yaw · cos pitch, −sin pitch, cos yaw · cos pitch)`` (x right, y down, z away from the
camera, as :mod:`.headpose`; the face's forward is toward the camera, so this is the direction
*reversed*, which changes no angle between two of them). Roll does not move the direction.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ..errors import ConfigError

__all__ = ["TASK_TARGETS", "NO_HIT", "NO_FACE", "CALIBRATION_FILE", "Target", "Calibration", "direction",
           "angle_between", "calibrate", "save_calibration", "load_calibration"]

TASK_TARGETS = ("robot", "plate", "tablet")
"""The paper's task objects, in the order the calibration asks for them."""
NO_HIT = "no_hit"
NO_FACE = "no_face"


def direction(yaw: Any, pitch: Any) -> np.ndarray:
    """Unit head directions, shape (..., 3), of ``yaw`` and ``pitch`` [deg] (scalars or arrays)."""
    y, p = np.radians(np.asarray(yaw, dtype=float)), np.radians(np.asarray(pitch, dtype=float))
    return np.stack([np.sin(y) * np.cos(p), -np.sin(p), np.cos(y) * np.cos(p)], axis=-1)


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The angle [deg] between unit directions ``a`` and ``b`` (broadcast over the last axis)."""
    return np.degrees(np.arccos(np.clip(np.sum(a * b, axis=-1), -1.0, 1.0)))


@dataclass(frozen=True)
class Target:
    """One target: its direction (``yaw``, ``pitch`` [deg]), angular ``radius_deg``, and the
    calibration frames it came from (``frames`` with a face, ``no_face`` without)."""

    name: str
    yaw: float
    pitch: float
    radius_deg: float
    frames: int = 0
    no_face: int = 0

    def as_dict(self) -> dict[str, Any]:
        return {"yaw": self.yaw, "pitch": self.pitch, "radius_deg": self.radius_deg, "frames": self.frames,
                "no_face": self.no_face}


@dataclass(frozen=True)
class Calibration:
    """The targets of one calibration, by name (in the order asked)."""

    targets: tuple[Target, ...]
    meta: dict[str, Any] = field(default_factory=dict)

    def classify(self, yaw: Any, pitch: Any) -> np.ndarray:
        """The target each head pose hits, shape like ``yaw``: a target's name, :data:`NO_HIT`,
        or :data:`NO_FACE` where yaw or pitch is NaN (no face in the frame)."""
        yaw_a, pitch_a = np.asarray(yaw, dtype=float), np.asarray(pitch, dtype=float)
        shape = np.broadcast(yaw_a, pitch_a).shape
        yaw_a, pitch_a = np.broadcast_to(yaw_a, shape).ravel(), np.broadcast_to(pitch_a, shape).ravel()
        out = np.full(yaw_a.shape, NO_HIT, dtype=object)
        face = np.isfinite(yaw_a) & np.isfinite(pitch_a)
        out[~face] = NO_FACE
        if self.targets and face.any():
            d = direction(yaw_a[face], pitch_a[face])[:, None, :]
            centres = np.stack([direction(t.yaw, t.pitch) for t in self.targets])[None, :, :]
            angles = angle_between(d, centres)  # (frames, targets)
            nearest = np.argmin(angles, axis=1)
            within = angles[np.arange(len(nearest)), nearest] <= np.array([t.radius_deg for t in self.targets])[nearest]
            names = np.array([t.name for t in self.targets], dtype=object)
            out[np.flatnonzero(face)[within]] = names[nearest[within]]
        return out.reshape(shape)

    def as_dict(self) -> dict[str, Any]:
        return {"targets": {t.name: t.as_dict() for t in self.targets}, **self.meta}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "<calibration>") -> "Calibration":
        targets = []
        for name, t in (data.get("targets") or {}).items():
            try:
                targets.append(Target(str(name), float(t["yaw"]), float(t["pitch"]), float(t["radius_deg"]),
                                      int(t.get("frames", 0)), int(t.get("no_face", 0))))
            except (KeyError, TypeError, ValueError) as exc:
                raise ConfigError(f"{source}: targets.{name}: needs numbers yaw, pitch and radius_deg ({exc})") from None
            if not 0 < targets[-1].radius_deg <= 180:
                raise ConfigError(f"{source}: targets.{name}.radius_deg: {targets[-1].radius_deg} is not in (0, 180]")
        if not targets:
            raise ConfigError(f"{source}: targets: none given; calibrate robot, plate and tablet first")
        return cls(tuple(targets), {k: v for k, v in data.items() if k != "targets"})


def calibrate(samples: Mapping[str, Sequence[tuple[float, float]]], spread: float = 1.5,
              min_radius_deg: float = 5.0, min_frames: int = 5, meta: dict[str, Any] | None = None) -> Calibration:
    """A :class:`Calibration` from each target's calibration frames, ``samples[name]`` =
    [(yaw, pitch), ...] in degrees (NaN where the frame had no face: counted, not used).

    Raises :class:`ValueError` naming the target when it has fewer than ``min_frames`` frames
    with a face (the person was not seen while looking at it: calibrate it again)."""
    targets = []
    for name, pairs in samples.items():
        arr = np.asarray(list(pairs), dtype=float).reshape(-1, 2)
        face = np.all(np.isfinite(arr), axis=1)
        good = arr[face]
        if len(good) < min_frames:
            raise ValueError(f"target {name!r}: {len(good)} frames with a face of {len(arr)} (at least {min_frames} "
                             "needed); the face was not seen while looking at it; calibrate it again")
        d = direction(good[:, 0], good[:, 1])
        mean = d.mean(axis=0)
        mean /= np.linalg.norm(mean)
        yaw = float(np.degrees(np.arctan2(mean[0], mean[2])))
        pitch = float(np.degrees(np.arcsin(np.clip(-mean[1], -1.0, 1.0))))
        radius = max(min_radius_deg, spread * float(np.percentile(angle_between(d, mean), 95)))
        targets.append(Target(str(name), round(yaw, 3), round(pitch, 3), round(min(radius, 180.0), 3),
                              int(face.sum()), int((~face).sum())))
    return Calibration(tuple(targets), dict(meta or {}))


CALIBRATION_FILE = "gaze_calibration.jsonl"
"""A participant's gaze calibrations, append-only: one line each; the last one counts, so a
calibration is redone by adding one, and every earlier one is kept."""


def save_calibration(path: str | Path, calibration: Calibration) -> None:
    """Append ``calibration`` to the participant's calibration file (synced to disk)."""
    from ..observers import JsonlLog, JsonlLogOptions

    log = JsonlLog(JsonlLogOptions(path=Path(path)))
    try:
        log.on_event({"event": "gaze_calibration", **calibration.as_dict()})
    finally:
        log.close()


def load_calibration(path: str | Path) -> Calibration | None:
    """The last calibration in ``path``, or ``None`` when there is none."""
    from ..study.store import read_events

    events = [e for e in read_events(Path(path)) if e.get("event") == "gaze_calibration"]
    if not events:
        return None
    data = {k: v for k, v in events[-1].items() if k not in ("event", "run_id", "logged_at")}
    return Calibration.from_dict(data, f"{path}: line {len(events)} of its calibrations")
