"""A fake camera to rehearse on: a pinhole camera that renders a tabletop scene from its pose.

The scene is a table (a horizontal plane), a plate on it (a disc) and flat-topped items on the
plate, each an outline (a function of base-frame ``(x, y)``) at the height of its top; the sides
of the items are not drawn (the view is from above, as a wrist camera over a plate). For every
pixel the ray through its centre is cast from the camera, meets the planes, and the nearest
surface hit gives its colour and its depth (the optical z [m], rounded to ``depth_unit_m`` as a
16-bit depth image in millimetres would be). What the picture shows is kept for tests: each
item's true mask and each pixel's true surface point (:class:`Rendered`).

:class:`FakeCamera` is a :class:`~.frames.Camera`: ``pose()`` says where its optical frame is (in
a run: the arm's forward kinematics at the joint positions), and :meth:`FakeCamera.latest`
renders the scene from there, stamped when drawn: a picture shows the scene as it is from its
pose, and is stamped with the latest time it is known to be so, the end of the drawing, unless
the pose changed while it was drawn (an arm moving the camera), when it is stamped with the time
its pose was read (so a picture drawn while the arm moved is older than the end of that
motion, and a run that needs one taken after the motion never uses it). :meth:`FakeCamera.stop`
rehearses a camera that stops publishing: the newest frame then stays the last one rendered.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .frames import Camera, CameraInfo, Frame

__all__ = ["SceneItem", "Scene", "Rendered", "FakeCameraOptions", "FakeCamera", "render", "look_at"]


@dataclass(frozen=True, eq=False)
class SceneItem:
    """A flat-topped item: ``inside(xy)`` (N, 2) base-frame [m] -> (N,) bool is its outline,
    ``top_z`` [m] the height of its top in the base frame, ``colour`` RGB 0-255; ``bound``
    ``(x, y, r)`` [m], when given, a circle the outline lies in (only the rays meeting it are tested)."""

    name: str
    colour: tuple[int, int, int]
    top_z: float
    inside: Callable[[np.ndarray], np.ndarray]
    bound: tuple[float, float, float] | None = None


@dataclass(frozen=True, eq=False)
class Scene:
    """A table at ``table_z`` [m], a plate of ``plate_radius`` [m] centred at ``plate_centre``
    (3,) [m] (its top at the centre's z), and ``items`` on it (base frame)."""

    table_z: float
    table_colour: tuple[int, int, int]
    plate_centre: tuple[float, float, float]
    plate_radius: float
    plate_colour: tuple[int, int, int]
    items: tuple[SceneItem, ...] = ()


@dataclass(frozen=True, eq=False)
class Rendered:
    """A rendered frame and what it truly shows.

    Attributes:
        frame: the frame.
        item: (H, W) int, the index in ``scene.items`` of the item each pixel shows, -1 for none.
        surface: (H, W, 3) the true base-frame point [m] each pixel's centre ray meets.
        names: the items' names, in the scene's order.
    """

    frame: Frame
    item: np.ndarray
    surface: np.ndarray
    names: tuple[str, ...] = field(default=())

    def mask(self, name: str) -> np.ndarray:
        """The true (H, W) bool mask of the item ``name``."""
        return self.item == self.names.index(name)


def look_at(eye, target, up=(1.0, 0.0, 0.0)) -> np.ndarray:
    """The (4, 4) pose of an optical frame (z forward, y down) at ``eye`` (3,) [m] looking at
    ``target`` (3,) [m], image up as near ``up`` as it can be (``up`` not along the view)."""
    eye, target = np.asarray(eye, dtype=float), np.asarray(target, dtype=float)
    z = target - eye
    z /= np.linalg.norm(z)
    y = -np.asarray(up, dtype=float)
    y = y - (y @ z) * z
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack((x, y, z))
    pose[:3, 3] = eye
    return pose


def render(scene: Scene, info: CameraInfo, pose: np.ndarray, stamp: float, depth_unit_m: float = 0.001,
           source: str = "fake camera") -> Rendered:
    """The scene from a camera at ``pose`` (4, 4) with ``info``'s intrinsics (module docstring)."""
    w, h, k = info.width, info.height, info.k
    jj, ii = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))  # K's pixel centres
    rays_cam = np.stack(((jj - k[0, 2]) / k[0, 0], (ii - k[1, 2]) / k[1, 1], np.ones_like(jj)), axis=-1).reshape(-1, 3)
    rays = rays_cam @ pose[:3, :3].T  # base-frame directions, optical z = 1 along each
    origin = pose[:3, 3]
    n = rays.shape[0]
    best_t = np.full(n, np.inf)
    colour = np.zeros((n, 3), dtype=np.uint8)
    item_of = np.full(n, -1, dtype=int)
    dz = rays[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        def hit(z: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            t = (z - origin[2]) / dz
            ok = np.isfinite(t) & (t > 0)
            xy = origin[:2] + np.where(ok, t, 0.0)[:, None] * rays[:, :2]
            return t, ok, xy

        t, ok, xy = hit(scene.table_z)
        closer = ok & (t < best_t)
        best_t[closer], colour[closer] = t[closer], scene.table_colour
        pc = np.asarray(scene.plate_centre, dtype=float)
        t, ok, xy = hit(pc[2])
        on = ok & (np.hypot(xy[:, 0] - pc[0], xy[:, 1] - pc[1]) <= scene.plate_radius) & (t < best_t)
        best_t[on], colour[on] = t[on], scene.plate_colour
        for index, item in enumerate(scene.items):
            idx = _window(item, pose, k, w, h)
            if idx is None:
                continue
            t = (item.top_z - origin[2]) / dz[idx]
            ok = np.isfinite(t) & (t > 0) & (t < best_t[idx])
            xy = origin[:2] + np.where(ok, t, 0.0)[:, None] * rays[idx, :2]
            if item.bound is not None:
                bx, by, br = item.bound
                ok &= (xy[:, 0] - bx) ** 2 + (xy[:, 1] - by) ** 2 <= br * br
            cand = np.flatnonzero(ok)
            inside = cand[np.asarray(item.inside(xy[cand]), dtype=bool)]
            hit_idx = idx[inside]
            best_t[hit_idx], colour[hit_idx], item_of[hit_idx] = t[inside], item.colour, index
    found = np.isfinite(best_t)
    depth = np.where(found, best_t, 0.0)  # optical z, since the rays have z = 1 in the optical frame
    if depth_unit_m > 0:
        depth = np.round(depth / depth_unit_m) * depth_unit_m
    surface = origin + np.where(found, best_t, np.nan)[:, None] * rays
    frame = Frame(colour.reshape(h, w, 3), depth.reshape(h, w).astype(np.float32), info, pose.copy(), float(stamp),
                  source)
    return Rendered(frame, item_of.reshape(h, w), surface.reshape(h, w, 3), tuple(i.name for i in scene.items))


def _window(item: SceneItem, pose: np.ndarray, k: np.ndarray, w: int, h: int) -> np.ndarray | None:
    """The flat indices of the pixels whose rays may meet ``item`` (all when it has no bound):
    the box of its bound's square projected on the image (a convex shape's projection lies in
    the box of its corners' when all are in front of the camera); None when it is off the image."""
    if item.bound is None:
        return np.arange(w * h)
    from .projection import project

    bx, by, br = item.bound
    corners = np.array([[bx + sx * br, by + sy * br, item.top_z] for sx in (-1, 1) for sy in (-1, 1)])
    uv, z = project(corners, pose, k)
    if np.any(z <= 0):
        return np.arange(w * h)
    c0, r0 = np.floor(uv.min(axis=0)).astype(int) - 1
    c1, r1 = np.ceil(uv.max(axis=0)).astype(int) + 1
    c0, r0, c1, r1 = max(c0, 0), max(r0, 0), min(c1, w), min(r1, h)
    if c0 >= c1 or r0 >= r1:
        return None
    return (np.arange(r0, r1)[:, None] * w + np.arange(c0, c1)[None, :]).ravel()


class FakeCameraOptions(BaseModel):
    """The fake camera's image (the Gen3 vision module's colour stream is 1280x720 at 30 Hz; 640x480 here)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    width: int = Field(640, ge=8, le=4096, description="[px]")
    height: int = Field(480, ge=8, le=4096, description="[px]")
    fx: float = Field(615.0, gt=0, description="focal length [px]")
    fy: float = Field(615.0, gt=0, description="focal length [px]")
    cx: float | None = Field(None, description="principal point [px] (default: the image's centre)")
    cy: float | None = Field(None, description="principal point [px] (default: the image's centre)")
    depth_unit_m: float = Field(0.001, ge=0, description="depth resolution [m] (0: exact)")
    frame_id: str = "camera_color_optical_frame"

    def info(self) -> CameraInfo:
        cx = (self.width - 1) / 2 if self.cx is None else self.cx
        cy = (self.height - 1) / 2 if self.cy is None else self.cy
        return CameraInfo.pinhole(self.width, self.height, self.fx, self.fy, cx, cy, self.frame_id)


class FakeCamera(Camera):
    """Renders ``scene`` from ``pose()`` whenever asked (module docstring).

    Attributes:
        last: the newest :class:`Rendered` (None before the first).
        rendered: how many frames were rendered.
    """

    name = "the fake camera"

    def __init__(self, scene: Scene | None = None, pose: Callable[[], np.ndarray] | None = None,
                 options: FakeCameraOptions | None = None, clock: Callable[[], float] = time.time):
        self.options = options or FakeCameraOptions()
        self.info = self.options.info()
        self.scene = scene
        self.pose = pose
        self.clock = clock
        self.last: Rendered | None = None
        self.rendered = 0
        self.stopped = False

    def show(self, scene: Scene, pose: Callable[[], np.ndarray] | None = None) -> None:
        """Look at ``scene`` (and take the pose from ``pose()`` when given)."""
        self.scene = scene
        if pose is not None:
            self.pose = pose

    def stop(self, stopped: bool = True) -> None:
        """Stop (or resume) taking pictures: :meth:`latest` keeps giving the last one."""
        self.stopped = stopped

    def capture(self) -> Rendered:
        """Render a frame now (whether stopped or not)."""
        if self.scene is None or self.pose is None:
            raise ValueError("the fake camera has no scene to look at yet (FakeCamera.show)")
        began = float(self.clock())
        pose = np.asarray(self.pose(), dtype=float)
        shot = render(self.scene, self.info, pose, 0.0, self.options.depth_unit_m, self.name)
        # stamped when drawn, or when its pose was read if the camera moved meanwhile (module docstring)
        stamp = float(self.clock()) if np.array_equal(np.asarray(self.pose(), dtype=float), pose) else began
        self.last = dataclasses.replace(shot, frame=dataclasses.replace(shot.frame, stamp=stamp))
        self.rendered += 1
        return self.last

    def latest(self) -> Frame | None:
        if self.stopped or self.scene is None or self.pose is None:
            return self.last.frame if self.last is not None else None
        return self.capture().frame
