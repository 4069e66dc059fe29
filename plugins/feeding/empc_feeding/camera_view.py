"""The robot's own picture of an item: a camera frame, the item's mask, its crop, the estimate
on it, and drawn points back into 3-D.

:class:`CameraPerception` takes the newest frame of the run's camera (never one older than
``max_frame_age_s`` or taken before the arm's last motion ended: it waits up to ``wait_s`` for a
good one, then holds the run with the reason, ``control.stop("camera", reason)``, and looks
again after Continue), segments it, and picks the segment of the plate's item: the one whose
centre, back-projected through the aligned depth, is nearest where the plate's layout puts the
item (the layout is assumed known to within ``match_radius_m``). The crop is the segment's
bounding box grown by ``margin`` on every side, made square and resampled to ``crop_px``; the
question shows it, its candidate spots come from the mask on it, and the skill estimator runs
on it (``passes`` passes, the paper's rule with the mask check).

Crop pixels map to frame pixels by one scale and offset (:class:`CameraCrop`), so an image angle
on the crop is the same angle on the frame; a drawn point becomes a base-frame point through the
frame's depth, intrinsics and pose (:func:`empc_core.perception.pixel_to_base`), a drawn angle
the utensil's rotation on the plate (:func:`empc_core.perception.drawn_angle_to_yaw`).
Variances in crop pixels² become m² with the crop's scale at the item's depth,
``(s · z / f_x)²`` [m/px]², ``s`` frame px per crop px.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from empc_core.errors import RunStopped
from empc_core.perception import (EstimateRequest, Frame, NoDepth, Segment, drawn_angle_to_yaw, estimate,
                                  frame_problem, pixel_to_base)

from .acquisition import Action
from .plates import FoodItem, Plate

__all__ = ["CameraViewOptions", "CameraCrop", "CameraPerception", "FrameUnavailable", "plate_context"]


class FrameUnavailable(RuntimeError):
    """No usable frame (the run was closed while waiting for one); the message says why."""


class CameraViewOptions(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    max_frame_age_s: float = Field(1.0, gt=0, description="a frame older than this is never used [s]")
    wait_s: float = Field(2.0, ge=0, description="how long to wait for a usable frame before holding the run [s]")
    poll_s: float = Field(0.05, gt=0, description="how often to look for one meanwhile [s]")
    depth_search_px: float = Field(3.0, ge=0, description="how far from a drawn point its depth may be taken [px]")
    margin: float = Field(0.5, ge=0, description="the crop's margin round the item's box, a fraction of its side")
    crop_px: int = Field(160, ge=16, le=2048, description="side of the crop shown and estimated on [px]")
    match_radius_m: float = Field(0.03, gt=0, description="how far the item may be from where the plate's layout "
                                                          "puts it [m]")
    passes: int = Field(16, ge=2, le=1024, description="skill estimator passes per estimate")


@dataclass(frozen=True, eq=False)
class CameraCrop:
    """The square crop of a frame round one item.

    Attributes:
        frame: the frame it was cut from.
        origin: ``(u0, v0)`` the crop's top-left corner on the frame [px].
        scale: frame px per crop px.
        image: (N, N, 3) uint8, the crop resampled to ``crop_px``.
        mask: (N, N) bool, the item's mask on it.
        frame_mask: (H, W) bool, the item's mask on the frame.
        plate_centre: (3,) the plate's centre in base_link [m] (plate-frame points are base points less it).
        surface_z: the item's top in base_link [m], the median of its mask's back-projected pixels.
        depth_search_px: how far from a drawn point its depth may be taken [frame px].

    It has the methods of :class:`~.render.Crop` that a question and the confidence use
    (``to_px``, ``from_px``, ``in_mask``, ``angle_to_image``, ``angle_from_image``, plate-frame
    points [m]), so the domain asks about it as about a drawn crop; points off the item's top
    are taken at its height.
    """

    frame: Frame
    origin: tuple[float, float]
    scale: float
    image: np.ndarray
    mask: np.ndarray
    frame_mask: np.ndarray
    plate_centre: tuple[float, float, float] = (0.0, 0.0, 0.0)
    surface_z: float = 0.0
    depth_search_px: float = 3.0

    def to_frame(self, pixels) -> np.ndarray:
        """Crop pixels (N, 2) as frame pixels (N, 2)."""
        p = np.asarray(pixels, dtype=float).reshape(-1, 2)
        return p * self.scale + np.asarray(self.origin)

    def to_crop(self, pixels) -> np.ndarray:
        """Frame pixels (N, 2) as crop pixels (N, 2)."""
        return (np.asarray(pixels, dtype=float).reshape(-1, 2) - np.asarray(self.origin)) / self.scale

    # -- the drawn crop's interface (plate-frame points [m]) -----------------------------------

    def _base(self, points) -> np.ndarray:
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        return np.column_stack((p + np.asarray(self.plate_centre[:2]), np.full(len(p), self.surface_z)))

    def to_px(self, points) -> np.ndarray:
        """Plate-frame points (N, 2) [m], on the item's top, as crop pixels (N, 2)."""
        from empc_core.perception import project

        return self.to_crop(project(self._base(points), self.frame.pose, self.frame.info.k)[0])

    def from_px(self, pixels) -> np.ndarray:
        """Crop pixels (N, 2) as plate-frame points (N, 2) [m] through the frame's depth;
        :class:`~empc_core.perception.NoDepth` for a pixel without depth near it."""
        base = np.array([self.to_base(p, self.depth_search_px) for p in np.asarray(pixels, dtype=float).reshape(-1, 2)])
        return base[:, :2] - np.asarray(self.plate_centre[:2])

    def in_mask(self, points) -> np.ndarray:
        """Whether plate-frame points (N, 2) [m] fall on the item's mask; (N,) bool."""
        return self.in_mask_px(self.to_px(points))

    def _centre(self) -> tuple[np.ndarray, np.ndarray]:
        rows, cols = np.nonzero(self.mask)
        pixel = np.array([cols.mean() + 0.5, rows.mean() + 0.5]) if rows.size else np.full(2, self.mask.shape[0] / 2)
        return pixel, self._base(self.from_px([pixel]))[0]

    def angle_to_image(self, angle: float) -> float:
        """A plate-frame angle [rad] as the image angle on the crop at the item's centre [rad]."""
        _, point = self._centre()
        step = 0.005 * np.array([math.cos(angle), math.sin(angle)])
        centre = point[:2] - np.asarray(self.plate_centre[:2])
        behind, ahead = self.to_px(np.vstack([centre - step, centre + step]))
        return math.atan2(-(ahead[1] - behind[1]), ahead[0] - behind[0])

    def angle_from_image(self, angle: float, pixel=None) -> float:
        """An image angle [rad] drawn at crop ``pixel`` (default: the item's centre) as the
        utensil's rotation on the plate [rad]."""
        if pixel is None:
            pixel, point = self._centre()
        else:
            point = self.to_base(pixel, self.depth_search_px)
        return self.yaw(pixel, angle, point)

    def in_mask_px(self, pixels) -> np.ndarray:
        """Whether crop pixels (N, 2) fall on the item's mask; (N,) bool (False off the crop)."""
        uv = np.floor(np.asarray(pixels, dtype=float).reshape(-1, 2)).astype(int)
        n = self.mask.shape[0]
        on = (uv[:, 0] >= 0) & (uv[:, 0] < n) & (uv[:, 1] >= 0) & (uv[:, 1] < n)
        hit = np.zeros(len(uv), dtype=bool)
        hit[on] = self.mask[uv[on, 1], uv[on, 0]]
        return hit

    def to_base(self, pixel, radius_px: float) -> np.ndarray:
        """A crop pixel as a base-frame point (3,) [m]; :class:`~empc_core.perception.NoDepth` when
        no depth is within ``radius_px`` frame pixels."""
        return pixel_to_base(self.frame, self.to_frame(pixel)[0], radius_px).point

    def yaw(self, pixel, image_angle: float, point_base) -> float:
        """A drawn image angle [rad] at crop ``pixel`` as the utensil's rotation on the plate [rad]."""
        return drawn_angle_to_yaw(self.frame, self.to_frame(pixel)[0], image_angle, point_base)

    def metres_per_px(self, depth_m: float) -> float:
        """One crop pixel at depth ``depth_m`` [m], in metres."""
        return self.scale * depth_m / float(self.frame.info.k[0, 0])


def _crop(frame: Frame, segment: Segment, options: CameraViewOptions, plate: Plate) -> CameraCrop:
    import cv2

    u0, v0, u1, v1 = segment.bbox
    side = max(u1 - u0, v1 - v0) * (1.0 + 2.0 * options.margin)
    cu, cv = 0.5 * (u0 + u1), 0.5 * (v0 + v1)
    origin = (cu - 0.5 * side, cv - 0.5 * side)
    n = options.crop_px
    scale = side / n
    # crop pixel centre (j + 0.5) ↦ frame coordinate origin + scale (j + 0.5); OpenCV's pixel centres are integers
    m = np.array([[scale, 0.0, origin[0] + 0.5 * scale - 0.5], [0.0, scale, origin[1] + 0.5 * scale - 0.5]])
    flags = cv2.WARP_INVERSE_MAP
    image = cv2.warpAffine(frame.colour, m, (n, n), flags=cv2.INTER_LINEAR | flags, borderMode=cv2.BORDER_REPLICATE)
    mask = cv2.warpAffine(segment.mask.astype(np.uint8), m, (n, n), flags=cv2.INTER_NEAREST | flags,
                          borderMode=cv2.BORDER_CONSTANT, borderValue=0).astype(bool)
    rows, cols = np.nonzero(segment.mask)
    pick = np.linspace(0, rows.size - 1, min(rows.size, 400)).astype(int)
    from empc_core.perception import back_project

    z = frame.depth[rows[pick], cols[pick]]
    ok = np.isfinite(z) & (z > 0)
    cam = back_project(np.column_stack((cols[pick][ok] + 0.5, rows[pick][ok] + 0.5)), z[ok], frame.info.k)
    surface_z = float(np.median(cam @ frame.pose[:3, :3].T[:, 2] + frame.pose[2, 3])) if ok.any() else plate.centre[2]
    for a in (image, mask):
        a.setflags(write=False)
    return CameraCrop(frame, origin, scale, image, mask, segment.mask, tuple(plate.centre), surface_z,
                      options.depth_search_px)


class CameraPerception:
    """The robot's picture of the plate's items (module docstring).

    Args:
        camera, segmenter, estimator: the run's (``empc_core.perception`` kinds).
        plate: the plate's layout (where each item is expected, base frame).
        options: :class:`CameraViewOptions`.
        control: returns the run's :class:`~empc_core.run_control.RunControl` (None between runs).
        moved_at: returns when the arm's last motion ended [s, Unix time], or None.
        clock: the time now [s, Unix time].
    """

    def __init__(self, camera: Any, segmenter: Any, estimator: Any, plate: Plate,
                 options: CameraViewOptions | None = None, control: Callable[[], Any] = lambda: None,
                 moved_at: Callable[[], float | None] = lambda: None, clock: Callable[[], float] = time.time,
                 sleep: Callable[[float], None] = time.sleep):
        self.camera, self.segmenter, self.estimator = camera, segmenter, estimator
        self.plate = plate
        self.options = options or CameraViewOptions()
        self.control, self.moved_at, self.clock, self.sleep = control, moved_at, clock, sleep
        self.holds: list[str] = []

    def frame(self) -> Frame:
        """A usable frame: waits, then holds the run with the reason until Continue, and again."""
        o = self.options
        name = getattr(self.camera, "name", "the camera")
        while True:
            deadline = self.clock() + o.wait_s
            while True:
                frame = self.camera.latest()
                why = frame_problem(frame, self.clock(), o.max_frame_age_s, self.moved_at(), name)
                if frame is None and getattr(self.camera, "problem", ""):
                    why = f"{name}: {self.camera.problem}"
                if not why:
                    return frame
                if self.clock() >= deadline:
                    break
                self.sleep(o.poll_s)
            self._hold(why)

    def _hold(self, why: str) -> None:
        """Hold the run with ``why`` (``control.stop("camera", why)``) and wait for Continue;
        :class:`FrameUnavailable` without a run to hold."""
        self.holds.append(why)
        control = self.control()
        if control is None:
            raise FrameUnavailable(why)
        control.stop("camera", why)
        # until Continue; the session's next checkpoint logs the presses (none are taken here)
        while control.stopped:
            if control.closed:
                raise RunStopped("the run was closed")
            self.sleep(self.options.poll_s)

    def locate(self, frame: Frame, item: FoodItem) -> Segment:
        """The segment of ``item``: nearest where the plate's layout puts it (module docstring)."""
        expected = self.plate.to_base([item.pose[:2]])[0]
        best, best_d = None, math.inf
        for segment in self.segmenter.segment(frame):
            rows, cols = np.nonzero(segment.mask)
            centre = (cols.mean() + 0.5, rows.mean() + 0.5)
            try:
                point = pixel_to_base(frame, centre, max(self.options.depth_search_px, 6.0)).point
            except NoDepth:
                continue
            d = float(np.hypot(*(point[:2] - expected[:2])))
            if d < best_d:
                best, best_d = segment, d
        if best is None or best_d > self.options.match_radius_m:
            raise LookupError(f"the {item.name.replace('_', ' ')} is not where the plate's layout puts it "
                              f"(nothing found within {self.options.match_radius_m * 100:.0f} cm)")
        return best

    def view(self, item: FoodItem, frame: Frame | None = None) -> CameraCrop:
        """The crop of ``item`` on a usable frame (or on ``frame``). An item the segmenter does
        not find where the plate's layout puts it holds the run with the reason, and after
        Continue it is looked for again on a new frame (never acted on without being seen)."""
        given = frame
        while True:
            frame = given if given is not None else self.frame()
            try:
                return _crop(frame, self.locate(frame, item), self.options, self.plate)
            except LookupError as exc:
                if given is not None:
                    raise
                name = getattr(self.camera, "name", "the camera")
                self._hold(f"{name}: {exc}: check the plate and the camera, then press Continue")

    def estimate(self, crop: CameraCrop, skill: str, description: str, rng: np.random.Generator):
        """The estimator's passes on ``crop``: (estimate in crop px, action in the plate frame [m],
        point variance [m²], the depth of the item's centre [m])."""
        points = 2 if skill == "scoop" else 1
        request = EstimateRequest(crop.image, crop.mask, skill, description, points=points, angle=skill != "scoop")
        est = estimate(self.estimator, request, self.options.passes, rng)
        base = np.array([crop.to_base(p, self.options.depth_search_px) for p in est.points])
        plate_xy = base[:, :2] - np.asarray(self.plate.centre[:2])
        if skill == "scoop":
            action = Action.scoop(plate_xy[0], plate_xy[1])
        else:
            action = Action(plate_xy, crop.yaw(est.points[0], est.angle, base[0]))
        depth = pixel_to_base(crop.frame, crop.to_frame(est.points[0])[0], self.options.depth_search_px).depth_m
        return est, action, est.point_variance * crop.metres_per_px(depth) ** 2, depth


_HIGHLIGHT = (255, 213, 0)
_OUTLINE = (25, 25, 25)


def plate_context(crop: CameraCrop, plate: Plate, size_px: int = 320) -> np.ndarray:
    """The camera's picture of the whole plate around the item, ``size_px`` square (H, W, 3)
    uint8, with the item's outline drawn in yellow (on a dark edge): the tablet's "where it is on
    the plate" picture, from the same frame as the crop. The square is the box of the plate's rim
    projected on the frame, with a tenth of margin."""
    import cv2

    from empc_core.perception import project

    frame = crop.frame
    angles = np.linspace(0.0, 2.0 * math.pi, 32, endpoint=False)
    cx, cy, cz = plate.centre
    rim = np.column_stack((cx + plate.radius * np.cos(angles), cy + plate.radius * np.sin(angles), np.full(32, cz)))
    uv, z = project(rim, frame.pose, frame.info.k)
    if np.any(z <= 0):
        uv = np.array([[0.0, 0.0], list(frame.size)])
    low, high = uv.min(axis=0), uv.max(axis=0)
    side = float(max(high - low)) * 1.1
    centre = 0.5 * (low + high)
    origin = centre - 0.5 * side
    scale = side / size_px
    m = np.array([[scale, 0.0, origin[0] + 0.5 * scale - 0.5], [0.0, scale, origin[1] + 0.5 * scale - 0.5]])
    image = cv2.warpAffine(frame.colour, m, (size_px, size_px), flags=cv2.INTER_AREA | cv2.WARP_INVERSE_MAP,
                           borderMode=cv2.BORDER_CONSTANT, borderValue=(0, 0, 0))
    mask = cv2.warpAffine(crop.frame_mask.astype(np.uint8), m, (size_px, size_px),
                          flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP)
    contours, _ = cv2.findContours(cv2.dilate(mask, np.ones((11, 11), np.uint8)), cv2.RETR_EXTERNAL,
                                   cv2.CHAIN_APPROX_SIMPLE)
    image = np.ascontiguousarray(image)
    cv2.drawContours(image, contours, -1, _OUTLINE, 9)
    cv2.drawContours(image, contours, -1, _HIGHLIGHT, 5)
    return image
