"""The assembly's state during a run: which part is held, where the inserted parts sit."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .perception import wrap_angle
from .scene import Part

__all__ = ["PartState", "AssemblyState"]


@dataclass
class PartState:
    """One part in one round of the plan.

    Attributes:
        held: the gripper holds it (a pick succeeded, it was not released yet).
        offset: (dx [m], dy [m], dyaw [rad]) of the part from its hole once inserted; ``None``
            while it was never inserted.
        fastened: a fasten succeeded.
    """

    held: bool = False
    offset: np.ndarray | None = None
    fastened: bool = False

    def in_place(self, part: Part) -> bool:
        """Inserted, within the hole's clearance and (keyed parts) its yaw tolerance."""
        if self.offset is None:
            return False
        lateral_ok = float(np.hypot(self.offset[0], self.offset[1])) <= part.kind.clearance_m
        yaw_ok = not part.kind.keyed or abs(float(wrap_angle(self.offset[2]))) <= part.kind.yaw_tolerance_rad
        return bool(lateral_ok and yaw_ok)

    def pose(self, part: Part) -> np.ndarray | None:
        """(x, y, yaw) of the inserted part in base_link [m, m, rad], or ``None``."""
        if self.offset is None:
            return None
        return np.array([part.hole_xy[0] + self.offset[0], part.hole_xy[1] + self.offset[1],
                         part.hole_yaw + self.offset[2]])


class AssemblyState:
    """Part states keyed by ``"round:part"`` (a new round of the plan starts from scratch)."""

    def __init__(self) -> None:
        self._parts: dict[str, PartState] = {}

    def reset(self) -> None:
        self._parts.clear()

    def get(self, key: str) -> PartState:
        return self._parts.setdefault(key, PartState())

    def visible_poses(self, round_: int, parts: list[Part]) -> dict[str, np.ndarray]:
        """Part name → (x, y, yaw) [m, m, rad] of the parts lying somewhere in round ``round_``:
        in the fixture once inserted, on the table until picked (a held part is not listed)."""
        out = {}
        for part in parts:
            ps = self.get(f"{round_}:{part.name}")
            pose = ps.pose(part)
            if pose is None and not ps.held:
                pose = np.array([part.xy[0], part.xy[1], part.yaw])
            if pose is not None:
                out[part.name] = pose
        return out
