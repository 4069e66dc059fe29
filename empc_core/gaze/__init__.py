"""Where the person looks: head pose per video frame (MediaPipe's face mesh and OpenCV's
solvePnP, the ``gaze`` extra), the task's targets from a calibration, and the paper's gaze
analysis of close vs deviated engagement (docs/study.md, Gaze).

Modules: :mod:`.headpose` (angles from landmarks), :mod:`.landmarks` (MediaPipe),
:mod:`.frames` (per-frame CSV, videos), :mod:`.targets` (calibration, hits), :mod:`.render`
(frames of known head turns from a photograph, for tests).
"""

__all__: list[str] = []
