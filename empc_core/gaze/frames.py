"""Per-frame head poses: estimated from a video file or from frames, and kept as one CSV.

``gaze_frames-K-CONDITION.csv`` (in the participant's folder) has one row per video frame:

* ``time``: the frame's time on the session log's clock (seconds since the epoch, the clock of
  ``logged_at``);
* ``face``: 1 when a face was found, 0 when not (then pitch, yaw, roll are empty: a frame
  without a face is counted, never filled in from its neighbours);
* ``pitch``, ``yaw``, ``roll`` [deg] (:mod:`.headpose`), ``reprojection_px``.

No image is kept: only these numbers.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

import numpy as np

from ..errors import ConfigError

__all__ = ["FRAME_FIELDS", "Frames", "format_row", "poses_of_frames", "poses_of_video", "write_frames_csv", "read_frames_csv"]

FRAME_FIELDS = ["time", "face", "pitch", "yaw", "roll", "reprojection_px"]


@dataclass(frozen=True)
class Frames:
    """Per-frame arrays, each shape (N,): ``time`` [s, the log's clock], ``face`` (bool), and
    ``pitch``, ``yaw``, ``roll`` [deg] (NaN where there is no face)."""

    time: np.ndarray
    face: np.ndarray
    pitch: np.ndarray
    yaw: np.ndarray
    roll: np.ndarray
    reprojection_px: np.ndarray

    def __len__(self) -> int:
        return len(self.time)

    @classmethod
    def from_rows(cls, rows: list[list[Any]]) -> "Frames":
        arr = np.array(rows, dtype=float).reshape(-1, len(FRAME_FIELDS))
        return cls(arr[:, 0], arr[:, 1] > 0.5, arr[:, 2], arr[:, 3], arr[:, 4], arr[:, 5])

    def longest_gap_s(self) -> float:
        """The longest run of frames without a face [s] (0 when every frame has one)."""
        best, start = 0.0, None
        for t, f in zip(self.time, self.face):
            if not f and start is None:
                start = t
            elif f and start is not None:
                best, start = max(best, t - start), None
        if start is not None and len(self.time):
            best = max(best, float(self.time[-1]) - start)
        return float(best)


def _row(time: float, pose: Any) -> list[Any]:
    if pose is None:
        return [time, 0, math.nan, math.nan, math.nan, math.nan]
    return [time, 1, pose.pitch, pose.yaw, pose.roll, pose.reprojection_px]


def poses_of_frames(frames: Iterable[tuple[float, np.ndarray]], landmarker: Any = None) -> Iterator[list[Any]]:
    """A row of :data:`FRAME_FIELDS` per ``(time, rgb_frame)``."""
    from .landmarks import FaceLandmarker

    own = landmarker is None
    landmarker = landmarker or FaceLandmarker(video=True)
    try:
        for time, rgb in frames:
            yield _row(float(time), landmarker.pose(rgb))
    finally:
        if own:
            landmarker.close()


def poses_of_video(path: str | Path, start_time: float, progress: Callable[[int, int], None] | None = None,
                   landmarker: Any = None) -> list[list[Any]]:
    """The rows of every frame of the video at ``path``, whose first frame was at ``start_time``
    (the log's clock): a frame's time is ``start_time`` + its position in the video
    (``CAP_PROP_POS_MSEC``, or frame number / fps where the container gives no times)."""
    import cv2

    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such video file")
    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        raise ConfigError(f"{path}: OpenCV cannot open it as a video (a supported container, e.g. MP4 or AVI)")
    fps = cap.get(cv2.CAP_PROP_FPS) or 0.0
    total = int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)

    def frames() -> Iterator[tuple[float, np.ndarray]]:
        n = 0
        while True:
            ok, bgr = cap.read()
            if not ok:
                return
            msec = cap.get(cv2.CAP_PROP_POS_MSEC)
            offset = n / fps if fps > 0 and not msec else msec / 1000.0
            n += 1
            if progress is not None:
                progress(n, total)
            yield start_time + offset, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)

    try:
        rows = list(poses_of_frames(frames(), landmarker))
    finally:
        cap.release()
    if not rows:
        raise ConfigError(f"{path}: the video has no frame OpenCV can read")
    return rows


def _fmt(v: Any, digits: int = 4) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.{digits}f}"
    return str(v)


def format_row(row: list[Any]) -> str:
    """One row as a CSV line (no newline): the time to the microsecond, angles to 1e-4 deg."""
    return ",".join([_fmt(float(row[0]), 6)] + [_fmt(v) for v in row[1:]])


def write_frames_csv(path: str | Path, rows: Iterable[list[Any]]) -> Path:
    """Write the rows atomically (the file appears whole or not at all)."""
    from ..atomic import write_text_atomic

    lines = [",".join(FRAME_FIELDS)] + [format_row(r) for r in rows]
    write_text_atomic(Path(path), "\n".join(lines) + "\n")
    return Path(path)


def read_frames_csv(path: str | Path) -> Frames:
    """The frames of a per-frame CSV; a malformed row is an error naming the file, the line,
    the field and the value."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read it ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        line = path.read_bytes()[:exc.start].count(b"\n") + 1
        raise ConfigError(f"{path}: line {line}: not UTF-8 text (byte {exc.start}); the file was changed, or not "
                          "written by empc") from None
    reader = csv.reader(text.splitlines())
    header = next(reader, None)
    if header != FRAME_FIELDS:
        raise ConfigError(f"{path}: line 1: the header is {header}; a per-frame file has {FRAME_FIELDS}")
    rows = []
    for n, row in enumerate(reader, 2):
        if len(row) != len(FRAME_FIELDS):
            raise ConfigError(f"{path}: line {n}: {len(row)} fields; give {len(FRAME_FIELDS)} ({', '.join(FRAME_FIELDS)})")
        values = []
        for name, cell in zip(FRAME_FIELDS, row):
            if cell == "" and name not in ("time", "face"):
                values.append(math.nan)
                continue
            try:
                values.append(float(cell))
            except ValueError:
                raise ConfigError(f"{path}: line {n}: {name}: {cell!r} is not a number") from None
        if values[1] not in (0.0, 1.0):
            raise ConfigError(f"{path}: line {n}: face: {row[1]!r}; give 1 (a face) or 0 (none)")
        if values[1] == 1.0 and any(math.isnan(v) for v in values[2:5]):
            raise ConfigError(f"{path}: line {n}: face is 1 but pitch, yaw or roll is empty")
        rows.append(values)
    frames = Frames.from_rows(rows)
    if len(frames) > 1 and np.any(np.diff(frames.time) < 0):
        k = int(np.flatnonzero(np.diff(frames.time) < 0)[0]) + 3
        raise ConfigError(f"{path}: line {k}: time goes backwards; frames are in the order recorded")
    return frames
