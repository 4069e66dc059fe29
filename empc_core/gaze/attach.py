"""A lab's own video of a run, attached after the study: head pose per frame on the session
log's clock, written as the run's ``gaze-K-CONDITION.csv`` (the video itself stays where the lab
keeps it; it is read, never copied or sent).

The video's clock is given by its start time on the log's clock (``start``), or by the run's
*sync mark*: at the start of each run the tablet shows "Sync mark K" and ``protocol.jsonl``
logs the moment (``sync_mark``); ``sync_at`` says how many seconds into the video the mark is
seen. Given both, they must agree within ``tolerance_s``; and the video must overlap the run's
steps, else it is the wrong video or the wrong clock, and nothing is written.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from .analysis import step_spans
from .frames import Frames, poses_of_video, write_frames_csv

__all__ = ["attach_video", "sync_time"]


def sync_time(protocol_events: list[dict[str, Any]], part: str) -> float | None:
    """The logged time of the run's sync mark (the last one, if the run was started again)."""
    marks = [float(e["at"]) for e in protocol_events if e.get("event") == "sync_mark" and e.get("part") == part]
    return marks[-1] if marks else None


def attach_video(folder: str | Path, pid: str, k: int, video: str | Path, start: float | None = None,
                 sync_at: float | None = None, tolerance_s: float = 1.0, progress: bool = False,
                 landmarker: Any = None) -> tuple[Path, dict[str, Any]]:
    """Estimate the head pose of every frame of ``video`` (run ``k`` of participant ``pid``) and
    write ``gaze-K-CONDITION.csv``; the file's path and a summary."""
    from ..study.store import ParticipantStore, read_events
    from .report import frames_file

    root = Path(folder) / pid
    try:
        info = json.loads((root / "participant.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        raise ConfigError(f"{root / 'participant.json'}: not there or unreadable; give the study folder and a "
                          "participant who started") from None
    order = info.get("order") or []
    if not 1 <= k <= len(order):
        raise ConfigError(f"--run {k}: participant {pid} has runs 1 to {len(order)} ({', '.join(order)})")
    condition = order[k - 1]
    part = f"run:{k}:{condition}"
    log = root / f"run-{k}-{condition}.jsonl"
    spans = step_spans(read_events(log))
    if not spans:
        raise ConfigError(f"{log}: no step logged yet; attach a video to a run that took place")
    target = root / frames_file(k, condition)
    if target.exists():
        raise ConfigError(f"{target}: already there (from the camera or an earlier attach); it is never overwritten — "
                          "move it away first to attach another video")
    mark = sync_time(read_events(root / "protocol.jsonl"), part)
    offset = None
    if sync_at is not None:
        if mark is None:
            raise ConfigError(f"{root / 'protocol.jsonl'}: no sync_mark logged for {part}; give --start instead of "
                              "--sync-at")
        if start is None:
            start = mark - sync_at
        offset = start + sync_at - mark
        if abs(offset) > tolerance_s:
            raise ConfigError(f"{video}: --start {start:.3f} puts the sync mark at {start + sync_at:.3f}, but the log has "
                              f"it at {mark:.3f} ({offset:+.3f} s, more than --tolerance {tolerance_s:g} s): the video's "
                              "clock does not match the log's; check the start time or the sync frame")
    if start is None:
        raise ConfigError("give --start (the video's first frame on the log's clock) or --sync-at (where the run's "
                          "sync mark is seen in the video)")
    rows = poses_of_video(video, start, landmarker=landmarker,
                          progress=_bar(progress, str(video)) if progress else None)
    frames = Frames.from_rows(rows)
    run_start, run_end = spans[0].start, spans[-1].end
    overlap = max(0.0, min(run_end, float(frames.time[-1])) - max(run_start, float(frames.time[0])))
    if overlap <= 0 or overlap < 0.5 * min(run_end - run_start, float(frames.time[-1] - frames.time[0]) or 1e-9):
        raise ConfigError(f"{video}: covers {frames.time[0]:.3f} to {frames.time[-1]:.3f} on the log's clock, the run "
                          f"{run_start:.3f} to {run_end:.3f} ({overlap:.1f} s in common): the video's clock does not match "
                          "the log's (or it is another run's video); nothing was written")
    write_frames_csv(target, rows)
    faces = int(frames.face.sum())
    store = ParticipantStore(Path(folder), pid)
    try:
        store.log({"event": "video_attached", "part": part, "video": str(Path(video).resolve()), "start": start,
                   "sync_offset_s": offset, "frames": len(frames), "faces": faces, "frames_file": target.name})
    finally:
        store.close()
    return target, {"frames": len(frames), "faces": faces, "start": start, "sync_offset_s": offset}


def _bar(on: bool, name: str):
    from tqdm import tqdm

    bar = tqdm(desc=f"head pose: {name}", unit="frame")

    def update(n: int, total: int) -> None:
        if total and bar.total != total:
            bar.total = total
        bar.update(n - bar.n)
        if total and n >= total:
            bar.close()

    return update
