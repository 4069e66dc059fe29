"""The robot arm in the monitor's 3D scene: a line through the link origins and a small
frame at every link, posed by forward kinematics of a :class:`KinematicChain`."""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

import numpy as np

from ..robots.chain import KinematicChain

if TYPE_CHECKING:
    import viser

__all__ = ["link_poses", "ArmView"]


def link_poses(chain: KinematicChain, q) -> tuple[np.ndarray, np.ndarray]:
    """Positions (m, 3) [m] and orientations (m, 3, 3) of every link of ``chain`` at joint
    positions ``q`` (n,) [rad], base to tip."""
    poses = chain.fk_all(np.asarray(q, dtype=float))
    stack = np.stack([poses[name] for name in chain.link_names])
    return stack[:, :3, 3], stack[:, :3, :3]


class ArmView:
    """Draws ``chain`` under ``prefix`` in ``scene`` and re-poses it with :meth:`show`.

    Each link is a frame node (its axes) with its bone to the next link's origin drawn inside
    it: in a serial chain the next origin is fixed in the link's own frame, so re-posing the arm
    only moves the frames (a transform per link), and the browser rebuilds no geometry.

    Args:
        scene: a viser scene (``server.scene``).
        chain: the robot.
        q: the initial joint positions (n,) [rad].
        prefix: the scene node it is drawn under (``/robot``; the planned arm's ``/planned``).
        color: the bones' colour (r, g, b) 0-255.
        show_axes: draw each link's axes (the planned arm beside the measured one has none).
    """

    LINK_COLOR = (90, 110, 140)
    PLANNED_COLOR = (120, 200, 120)

    def __init__(self, scene: "viser.SceneApi", chain: KinematicChain, q: Sequence[float], prefix: str = "/robot",
                 color: Sequence[int] | None = None, show_axes: bool = True):
        from viser import transforms

        self._so3 = transforms.SO3
        self.chain = chain
        self.q = np.asarray(q, dtype=float)
        positions, rotations = link_poses(chain, self.q)
        self._frames = []
        for k, name in enumerate(chain.link_names):
            frame = scene.add_frame(f"{prefix}/{k}_{name}", show_axes, axes_length=0.06, axes_radius=0.004,
                                    wxyz=self._so3.from_matrix(rotations[k]).wxyz, position=positions[k])
            if k + 1 < len(positions):
                bone = rotations[k].T @ (positions[k + 1] - positions[k])  # the next origin, in this link's frame
                scene.add_line_segments(f"{prefix}/{k}_{name}/bone",
                                        np.array([[[0.0, 0.0, 0.0], bone]], dtype=np.float32),
                                        tuple(color or self.LINK_COLOR), thickness=0.03)
            self._frames.append(frame)

    @property
    def visible(self) -> bool:
        return bool(self._frames) and self._frames[0].visible

    @visible.setter
    def visible(self, value: bool) -> None:
        for frame in self._frames:
            frame.visible = bool(value)

    def show(self, q: Sequence[float]) -> None:
        """Pose the arm at joint positions ``q`` (n,) [rad]."""
        self.q = np.asarray(q, dtype=float)
        positions, rotations = link_poses(self.chain, self.q)
        for frame, position, rotation in zip(self._frames, positions, rotations):
            frame.wxyz = self._so3.from_matrix(rotation).wxyz
            frame.position = position
