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
    """Draws ``chain`` under ``/robot`` in ``scene`` and re-poses it with :meth:`show`.

    Args:
        scene: a viser scene (``server.scene``).
        chain: the robot.
        q: the initial joint positions (n,) [rad].
    """

    LINK_COLOR = (90, 110, 140)

    def __init__(self, scene: "viser.SceneApi", chain: KinematicChain, q: Sequence[float]):
        from viser import transforms

        self._so3 = transforms.SO3
        self.chain = chain
        self.q = np.asarray(q, dtype=float)
        positions, rotations = link_poses(chain, self.q)
        self._links = scene.add_line_segments("/robot/links", self._segments(positions), self.LINK_COLOR,
                                              thickness=0.03)
        self._frames = scene.add_batched_axes("/robot/frames", self._wxyzs(rotations), positions,
                                              axes_length=0.06, axes_radius=0.004)

    def show(self, q: Sequence[float]) -> None:
        """Pose the arm at joint positions ``q`` (n,) [rad]."""
        self.q = np.asarray(q, dtype=float)
        positions, rotations = link_poses(self.chain, self.q)
        self._links.points = self._segments(positions)
        self._frames.batched_positions = positions.astype(np.float32)
        self._frames.batched_wxyzs = self._wxyzs(rotations)

    @staticmethod
    def _segments(positions: np.ndarray) -> np.ndarray:
        return np.stack([positions[:-1], positions[1:]], axis=1).astype(np.float32)

    def _wxyzs(self, rotations: np.ndarray) -> np.ndarray:
        return np.stack([self._so3.from_matrix(r).wxyz for r in rotations]).astype(np.float32)
