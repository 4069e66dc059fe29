"""Segmenters: the items in a frame and their masks.

A segmenter is a registered kind (``empc_register_segmenters``): ``segment(frame)`` returns
:class:`Segment` s. A lab's can be its own model in process (SAM, ...), or a ROS node publishing
masks that a segmenter of the lab's subscribes to. The built-in :class:`ClassicalSegmenter`
(OpenCV) is enough for a plain plate and the fake camera: the plate is the largest region of the
plate's colour, its convex hull the plate seen whole; the pixels in it whose colour is far from
the plate's are the food; where two foods touch, a watershed from markers of uniform colour
splits them. It assumes a plain plate of one colour, in view and not hidden by more than the
food on it.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .frames import Frame

__all__ = ["Segment", "Segmenter", "ClassicalSegmenterOptions", "ClassicalSegmenter", "mask_iou"]


@dataclass(frozen=True, eq=False)
class Segment:
    """One item found in a frame.

    Attributes:
        mask: (H, W) bool on the frame.
        bbox: ``(u0, v0, u1, v1)`` [px] the mask's bounding box (``u1``, ``v1`` exclusive).
        label: what the item is, when the segmenter says ("" when not).
        score: the segmenter's confidence in [0, 1].
    """

    mask: np.ndarray
    bbox: tuple[int, int, int, int]
    label: str = ""
    score: float = 1.0

    @classmethod
    def from_mask(cls, mask: np.ndarray, label: str = "", score: float = 1.0) -> "Segment":
        rows, cols = np.nonzero(mask)
        bbox = (int(cols.min()), int(rows.min()), int(cols.max()) + 1, int(rows.max()) + 1) if rows.size else (0, 0, 0, 0)
        return cls(np.asarray(mask, dtype=bool), bbox, label, score)


class Segmenter(ABC):
    """Finds the items in a frame."""

    name = "segmenter"

    @abstractmethod
    def segment(self, frame: Frame) -> list[Segment]:
        """The items in ``frame``, largest first."""


def mask_iou(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two (H, W) bool masks (0 when both are empty)."""
    union = np.logical_or(a, b).sum()
    return float(np.logical_and(a, b).sum() / union) if union else 0.0


class ClassicalSegmenterOptions(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    plate_colour: tuple[int, int, int] = Field((245, 245, 240), description="RGB of the plate, 0-255")
    colour_distance: float = Field(40.0, gt=0, description="RGB distance from the plate's colour that is food")
    edge_distance: float = Field(30.0, gt=0, description="RGB distance between neighbours that is an edge "
                                                         "between two foods")
    min_area_px: int = Field(30, ge=1, description="smaller pieces are dropped [px]")


class ClassicalSegmenter(Segmenter):
    """The built-in OpenCV segmenter (module docstring)."""

    name = "classical"

    def __init__(self, options: ClassicalSegmenterOptions | None = None):
        self.options = options or ClassicalSegmenterOptions()

    def segment(self, frame: Frame) -> list[Segment]:
        import cv2

        o = self.options
        image = np.asarray(frame.colour, dtype=np.float32)
        plate = np.linalg.norm(image - np.asarray(o.plate_colour, dtype=np.float32), axis=-1) <= o.colour_distance
        count, regions, stats, _ = cv2.connectedComponentsWithStats(plate.astype(np.uint8), connectivity=8)
        if count < 2:
            return []
        largest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        contours, _ = cv2.findContours((regions == largest).astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        whole = np.zeros(plate.shape, np.uint8)
        cv2.fillPoly(whole, [cv2.convexHull(np.vstack(contours))], 1)
        food = whole.astype(bool) & ~plate
        food_u8 = cv2.morphologyEx(food.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
        # an edge where neighbouring pixels differ in colour: markers are the food away from edges
        blurred = cv2.GaussianBlur(frame.colour, (3, 3), 0).astype(np.float32)
        dx = np.linalg.norm(cv2.Sobel(blurred, cv2.CV_32F, 1, 0, ksize=3), axis=-1) / 4.0
        dy = np.linalg.norm(cv2.Sobel(blurred, cv2.CV_32F, 0, 1, ksize=3), axis=-1) / 4.0
        edges = np.hypot(dx, dy) > o.edge_distance
        inner = (food_u8 > 0) & ~cv2.dilate(edges.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
        count, markers = cv2.connectedComponents(inner.astype(np.uint8), connectivity=4)
        markers = markers.astype(np.int32) + 1  # 1: background, 2...: pieces of food
        markers[(food_u8 > 0) & ~inner] = 0  # unknown: the watershed decides
        markers[food_u8 == 0] = 1
        labels = cv2.watershed(np.ascontiguousarray(frame.colour[:, :, ::-1]), markers)
        # the watershed's own lines (-1) run round every piece: give them to the neighbouring piece
        line = labels == -1
        grown = cv2.dilate(labels.astype(np.float32), np.ones((3, 3), np.uint8)).astype(np.int32)
        labels[line] = grown[line]
        segments = []
        for index in range(2, count + 1):
            mask = (labels == index) & (food_u8 > 0)
            if mask.sum() >= o.min_area_px:
                segments.append(Segment.from_mask(mask))
        segments.sort(key=lambda s: -int(s.mask.sum()))
        return segments
