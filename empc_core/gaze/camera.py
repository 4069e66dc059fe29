"""The participant's camera during a study (OpenCV ``VideoCapture``): head pose estimated live
on the lab computer, each frame's row appended to the run's per-frame file as it comes (the
time on the session log's clock, ``time.time()``), the images kept only when the participant
agreed to a recording (``record_video``, then an MJPG ``.avi`` beside it).

Bad input never stops the study: a camera that cannot be opened raises :class:`CameraError`
before anything starts (the protocol logs it and goes on without gaze); a camera that stops
giving frames for ``stall_s`` seconds ends the capture, keeps every row so far, and says so
through ``on_problem``.
"""

from __future__ import annotations

import math
import threading
import time
from pathlib import Path
from typing import Any, Callable

from ..errors import EmpcError
from .frames import FRAME_FIELDS, format_row

__all__ = ["CameraError", "FrameAppender", "CameraCapture"]


class CameraError(EmpcError):
    """The camera cannot be used (not there, busy, gives no frames)."""


class FrameAppender:
    """Per-frame rows appended to a CSV (header first when the file is new; a row cut by a crash
    is the only thing lost), flushed every ``flush_every`` rows and at :meth:`close`."""

    def __init__(self, path: str | Path, flush_every: int = 15):
        self.path = Path(path)
        new = not self.path.exists() or self.path.stat().st_size == 0
        self._fh = open(self.path, "a", encoding="utf-8", newline="")
        if new:
            self._fh.write(",".join(FRAME_FIELDS) + "\n")
        self._n = 0
        self.flush_every = flush_every

    def append(self, row: list[Any]) -> None:
        self._fh.write(format_row(row) + "\n")
        self._n += 1
        if self._n % self.flush_every == 0:
            self._fh.flush()

    def close(self) -> None:
        if not self._fh.closed:
            self._fh.flush()
            self._fh.close()


class CameraCapture:
    """Read ``camera`` at up to ``fps`` in a thread; :meth:`start` a file, :meth:`stop` it."""

    def __init__(self, camera: int | str, fps: float = 15.0, width: int = 640, height: int = 480,
                 stall_s: float = 3.0, on_problem: Callable[[str, str], None] | None = None,
                 opener: Callable[[Any], Any] | None = None, landmarker: Any = None):
        import cv2

        self.camera, self.fps, self.stall_s = camera, float(fps), float(stall_s)
        self.on_problem = on_problem or (lambda kind, text: None)
        self._cap = (opener or cv2.VideoCapture)(camera)
        if not self._cap.isOpened():
            raise CameraError(f"camera {camera!r}: OpenCV cannot open it (not connected, in use by another program, "
                              "or no permission); the study goes on without gaze")
        self._cap.set(cv2.CAP_PROP_FRAME_WIDTH, width)
        self._cap.set(cv2.CAP_PROP_FRAME_HEIGHT, height)
        ok, frame = self._cap.read()
        if not ok or frame is None:
            self._cap.release()
            raise CameraError(f"camera {camera!r}: opened but gives no frame; the study goes on without gaze")
        self._landmarker = landmarker
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self.frames = 0
        self.faces = 0
        self.stopped_by_itself = False
        self._recent: list[tuple[float, float]] = []  # (yaw, pitch) of the frames since take_recent
        self._lock = threading.Lock()

    def run_into(self, path: str | Path, video_path: str | Path | None = None) -> None:
        """Start writing rows to ``path`` (and images to ``video_path`` when given)."""
        if self._thread is not None:
            raise RuntimeError("the camera is already capturing")
        self._stop.clear()
        self.stopped_by_itself = False
        self._thread = threading.Thread(target=self._loop, args=(Path(path), video_path), daemon=True,
                                        name="empc-camera")
        self._thread.start()

    def _loop(self, path: Path, video_path: str | Path | None) -> None:
        import cv2

        from .landmarks import FaceLandmarker

        out = FrameAppender(path)
        writer = None
        landmarker = self._landmarker or FaceLandmarker(video=True)
        period = 1.0 / self.fps
        last_ok = time.monotonic()
        try:
            while not self._stop.is_set():
                began = time.monotonic()
                ok, bgr = self._cap.read()
                now = time.time()
                if not ok or bgr is None:
                    if time.monotonic() - last_ok > self.stall_s:
                        self.stopped_by_itself = True
                        self.on_problem("camera_stopped", f"camera {self.camera!r} gave no frame for {self.stall_s:g} s; "
                                        f"{self.frames} frames are kept in {path}, the run goes on without gaze")
                        return
                    time.sleep(0.05)
                    continue
                last_ok = time.monotonic()
                if video_path is not None and writer is None:
                    h, w = bgr.shape[:2]
                    writer = cv2.VideoWriter(str(video_path), cv2.VideoWriter_fourcc(*"MJPG"), self.fps, (w, h))
                if writer is not None:
                    writer.write(bgr)
                pose = landmarker.pose(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
                self.frames += 1
                self.faces += pose is not None
                with self._lock:
                    self._recent.append((math.nan, math.nan) if pose is None else (pose.yaw, pose.pitch))
                out.append([now, 0, math.nan, math.nan, math.nan, math.nan] if pose is None else
                           [now, 1, pose.pitch, pose.yaw, pose.roll, pose.reprojection_px])
                rest = period - (time.monotonic() - began)
                if rest > 0:
                    self._stop.wait(rest)
        finally:
            out.close()
            if writer is not None:
                writer.release()
            if self._landmarker is None:
                landmarker.close()

    def take_recent(self) -> list[tuple[float, float]]:
        """(yaw, pitch) of every frame since the last call (NaN without a face), and forget them."""
        with self._lock:
            recent, self._recent = self._recent, []
        return recent

    def stop(self) -> None:
        """Stop writing (the file is complete when this returns)."""
        if self._thread is not None:
            self._stop.set()
            self._thread.join()
            self._thread = None

    def close(self) -> None:
        self.stop()
        self._cap.release()
