"""The camera in a study's protocol (``gaze:`` in the study file): the participant's consent,
the gaze calibration before the first run, head poses during each run, and what is logged.

Everything goes in the participant's folder and stays there:

* ``consent.json`` — the consent questions as asked and the answers (also in ``protocol.jsonl``);
* ``gaze_calibration.jsonl`` (append-only; the last line counts, a redone calibration adds one),
  ``gaze_calibration-N-TARGET.csv`` (the calibration frames' head poses), ``gaze_calibration.png``;
* ``gaze-K-CONDITION.csv`` — the per-frame head poses of the K-th run (:mod:`.frames`);
* ``video-K-CONDITION.avi`` — only when the study asks for ``record_video`` and the person agreed.

Whatever goes wrong with the camera — none, it stops, the person declines, the face is not seen
— is logged in ``protocol.jsonl`` (``gaze_unavailable``, ``camera_stopped``, ``gaze_declined``)
and said to the operator, and the study goes on without gaze; nothing already written is lost.
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np

from ..study.instruments import Item
from .camera import CameraCapture, CameraError
from .figures import calibration_figure
from .frames import read_frames_csv, write_frames_csv
from .targets import CALIBRATION_FILE, calibrate, load_calibration, save_calibration

__all__ = ["consent_items", "StudyGaze", "MIN_LIVE_FPS"]

MIN_LIVE_FPS = 10
"""The live path must estimate at least this many frames a second (benchmarks/bench_gaze.py)."""


def consent_items(settings: Any) -> tuple[Item, ...]:
    """The consent questions (yes/no) the tablet asks before the camera is used."""
    items = [Item(id="consent_camera", kind="yes_no",
                  prompt="May the camera in front of you follow which way your head is turned during the study?",
                  note="Only the head's angles are kept, on this computer, in your study folder; never sent anywhere. "
                       "If you say no, the study goes on the same without the camera.")]
    if settings.record_video:
        items.append(Item(id="consent_video", kind="yes_no",
                          prompt="May we also keep the video of your face from the camera?",
                          note="It stays in your study folder on this computer and is deleted when the study "
                               "says so. If you say no, only the angles are kept."))
    return tuple(items)


class StudyGaze:
    """The gaze side of one participant's protocol (``runner``: the protocol's runner)."""

    def __init__(self, runner: Any):
        self.runner = runner
        self.settings = runner.study.gaze
        self.camera: CameraCapture | None = None
        self.camera_problem: str | None = None
        self.rng = np.random.default_rng([int(runner.study.simulated.seed), 7_919,
                                          int(getattr(runner.agent, "index", 0) or 0)])

    # -- what the participant agreed to -------------------------------------------------------

    def consent(self) -> dict[str, bool]:
        data = self.runner.store.read_json("consent.json") or {}
        return {"camera": bool(data.get("camera")), "video": bool(data.get("video"))}

    def _say(self, event: str, text: str) -> None:
        self.runner._emit({"event": event, "what": text})
        if not self.runner.agent.simulated:
            print(f"{self.runner.store.pid}: {text}", file=sys.stderr, flush=True)

    def _open(self) -> CameraCapture | None:
        if self.camera is not None or self.camera_problem is not None:
            return self.camera
        try:
            from .landmarks import require_mediapipe

            require_mediapipe()
            self.camera = CameraCapture(self.settings.camera, self.settings.fps, self.settings.width,
                                        self.settings.height, on_problem=self._say)
        except Exception as exc:  # noqa: BLE001 - any camera failure leaves the study going on
            self.camera_problem = str(exc)
            self._say("gaze_unavailable", str(exc))
        return self.camera

    # -- the calibration ------------------------------------------------------------------------

    def calibrate(self, part: Any) -> dict[str, Any]:
        if not self.consent()["camera"]:
            self._say("gaze_declined", "the participant declined the camera; no gaze is recorded")
            return {"skipped": "declined"}
        store, agent = self.runner.store, self.runner.agent
        number = len([e for e in store.events() if e.get("event") == "gaze_calibrated"]) + 1
        if agent.simulated:
            from .simulated import simulated_calibration_samples

            samples = simulated_calibration_samples(self.settings, self.rng)
        else:
            camera = self._open()
            if camera is None:
                return {"skipped": "no camera"}
            samples = {}
            for target in self.settings.targets:
                path = store.file(f"gaze_calibration-{number}-{target}.csv")
                path.unlink(missing_ok=True)  # a calibration cut short is done again from its start
                agent.ready({"kind": "ready", "title": "Where you look",
                             "prompt": f"Please look at the {target} and keep looking at it.",
                             "note": f"Press the button, then look at the {target} for "
                                     f"{self.settings.calibration_seconds:g} seconds until this screen changes.",
                             "button": f"I'm looking at the {target}", "progress": ""})
                agent.say(f"Keep looking at the {target}…")
                camera.run_into(path)
                time.sleep(self.settings.calibration_seconds)
                camera.stop()
                frames = read_frames_csv(path)
                samples[target] = list(zip(frames.yaw.tolist(), frames.pitch.tolist()))
        try:
            calibration = calibrate(samples, meta={"number": number, "at": round(time.time(), 3),
                                                   "source": "simulated" if agent.simulated else "camera"})
        except ValueError as exc:
            self._say("gaze_unavailable", f"gaze calibration {number}: {exc}; the study goes on without gaze (redo it "
                      "with --redo-gaze-calibration)")
            return {"skipped": "face not seen"}
        save_calibration(store.file(CALIBRATION_FILE), calibration)
        calibration_figure(store.file("gaze_calibration.png"), calibration, samples)
        self.runner._emit({"event": "gaze_calibrated", "number": number, **calibration.as_dict()})
        if not agent.simulated:
            agent.say("Thank you.")
        return {"targets": {t.name: t.as_dict() for t in calibration.targets}}

    # -- the runs ---------------------------------------------------------------------------------

    def _frames_path(self, part: Any):
        from .report import frames_file

        return self.runner.store.file(frames_file(part.k, part.condition))

    def start_run(self, part: Any) -> bool:
        """Show and log the run's sync mark, and start the camera for a person's run (True when
        it runs)."""
        if self.runner.agent.simulated:
            return False
        self.runner.agent.say(f"Sync mark {part.k}")  # a lab's own video sees it: `study attach-video --sync-at`
        self.runner._emit({"event": "sync_mark", "part": part.name})
        if not self.consent()["camera"]:
            return False
        camera = self._open()
        if camera is None:
            return False
        video = self.runner.store.file(f"video-{part.k}-{part.condition}.avi") if (
            self.settings.record_video and self.consent()["video"]) else None
        if video is not None and video.exists():  # a resumed run: never overwrite a video
            video = video.with_name(f"{video.stem}-{int(time.time())}.avi")
        camera.run_into(self._frames_path(part), video)
        self._started = (time.monotonic(), camera.frames)
        self.runner._emit({"event": "camera_started", "part": part.name, "frames_file": self._frames_path(part).name,
                           "video": None if video is None else video.name})
        return True

    def bind(self, session: Any) -> None:
        """Hand the session where the person looked at each step's end (the ``gaze`` event; the
        estimator weighs it when its ``observation.gaze`` is on)."""
        if self.camera is not None and not self.runner.agent.simulated:
            self.camera.take_recent()  # the frames before the run are not the first step's
            session.gaze_share = self.share

    def share(self, t: int, g_des: float) -> tuple[int, int] | None:
        """(frames on a task target, frames with a face) since the previous step's end."""
        from .targets import NO_FACE, NO_HIT

        if self.camera is None:
            return None
        calibration = load_calibration(self.runner.store.file(CALIBRATION_FILE))
        recent = self.camera.take_recent()
        if calibration is None or not recent:
            return None
        yaw, pitch = np.array(recent, dtype=float).T
        hits = calibration.classify(yaw, pitch)
        faces = int(np.sum(hits != NO_FACE))
        return int(np.sum((hits != NO_FACE) & (hits != NO_HIT))), faces

    def stop_run(self, part: Any) -> None:
        if self.camera is not None:
            self.camera.stop()
            began, before = getattr(self, "_started", (time.monotonic(), self.camera.frames))
            seconds = time.monotonic() - began
            rate = (self.camera.frames - before) / seconds if seconds > 0 else 0.0
            self.runner._emit({"event": "camera_stopped_run", "part": part.name, "frames": self.camera.frames - before,
                               "faces": self.camera.faces, "frames_per_s": round(rate, 2)})
            if seconds > 5 and rate < MIN_LIVE_FPS:
                self._say("gaze_slow", f"{part.name}: head pose kept up with {rate:.1f} frames/s, below "
                          f"{MIN_LIVE_FPS} (a slow or busy lab computer; lower gaze.fps or gaze.width); the frames "
                          "are kept, the tables use them as they are")

    def after_run(self, part: Any) -> None:
        """A simulated participant's head poses for the run just logged (synthetic, from their
        true engagement; :mod:`.simulated`)."""
        if not self.runner.agent.simulated or not self.consent()["camera"]:
            return
        path = self._frames_path(part)
        if path.exists():
            return
        calibration = load_calibration(self.runner.store.file(CALIBRATION_FILE))
        if calibration is None:
            return
        from ..study.store import read_events
        from .simulated import simulated_frames

        events = read_events(self.runner.store.file(f"run-{part.k}-{part.condition}.jsonl"))
        person = self.runner.agent.person
        exp = self.runner._experience(part.k, part.condition)
        true_dev = np.abs(exp.engagement - person.g_des)
        rng = np.random.default_rng([int(self.runner.study.simulated.seed), 7_919, int(self.runner.agent.index), part.k])
        write_frames_csv(path, simulated_frames(events, true_dev, self.settings, calibration, rng))

    def close(self) -> None:
        if self.camera is not None:
            self.camera.close()
            self.camera = None
