"""The tablet's picture of a section: the head seen by the arm's camera, the section highlighted.

The camera looks at the section's centre along its inward normal (orthographic projection), the
image's up the direction towards the crown (``−e_θ``), ``px_per_m`` pixels per metre, the
head's centre in the middle of the image. Pixel coordinates follow ``docs/ui.md``: ``(u, v)``
with ``u`` to the right and ``v`` downwards [px], ``(0, 0)`` the top-left corner. A pixel on the
head maps back to the visible surface point under it; one off the head maps to nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .head import Head, Section

__all__ = ["RenderOptions", "SectionView", "render_section"]


class RenderOptions(BaseModel):
    """Image size, scale and colours; defaults in ``defaults.yaml`` (``render``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    size_px: int = Field(ge=16, le=1024, description="side of the square image [px]")
    px_per_m: float = Field(gt=0, description="image scale [px/m]")
    hair_colour: tuple[int, int, int]
    highlight_colour: tuple[int, int, int]
    background_colour: tuple[int, int, int]


@dataclass(frozen=True, eq=False)
class SectionView:
    """One section's image and its pixel mapping.

    Attributes:
        image: (H, W, 3) uint8 RGB.
        normal, right, up: (3,) the view direction's opposite and the image axes in base_link.
    """

    head: Head
    image: np.ndarray
    normal: np.ndarray
    right: np.ndarray
    up: np.ndarray
    px_per_m: float

    def to_px(self, points) -> np.ndarray:
        """Pixels (N, 2) [px] of base-frame points (N, 3) [m]."""
        d = np.asarray(points, dtype=float).reshape(-1, 3) - self.head.centre
        size = self.image.shape[1]
        return np.stack([size / 2 + self.px_per_m * (d @ self.right), size / 2 - self.px_per_m * (d @ self.up)], axis=1)

    def from_px(self, pixels) -> np.ndarray:
        """Visible surface points (N, 3) [m] under pixels (N, 2) [px]; NaN rows off the head."""
        px = np.asarray(pixels, dtype=float).reshape(-1, 2)
        size = self.image.shape[1]
        a = (px[:, 0] - size / 2) / self.px_per_m
        b = (size / 2 - px[:, 1]) / self.px_per_m
        h2 = self.head.radius ** 2 - a ** 2 - b ** 2
        depth = np.sqrt(np.where(h2 >= 0, h2, np.nan))
        return self.head.centre + a[:, None] * self.right + b[:, None] * self.up + depth[:, None] * self.normal


def render_section(head: Head, section: Section, options: RenderOptions) -> SectionView:
    """The image of ``section`` with Lambert shading, the other sections' hair darker."""
    n = head.direction(section.theta, section.phi)
    e_theta, _ = head.tangents(section.theta, section.phi)
    up = -e_theta
    right = np.cross(-n, up)
    size = options.size_px
    centres = (np.arange(size) + 0.5 - size / 2) / options.px_per_m
    a, b = np.meshgrid(centres, -centres)  # rows downwards: b decreases
    h2 = head.radius ** 2 - a ** 2 - b ** 2
    on = h2 >= 0
    depth = np.sqrt(np.where(on, h2, 0.0))
    points = head.centre + a[..., None] * right + b[..., None] * up + depth[..., None] * n
    shade = np.clip(depth / head.radius, 0.0, 1.0)[..., None]
    inside = head.inside(section, points) & on
    hair = np.asarray(options.hair_colour, dtype=float)
    lit = np.asarray(options.highlight_colour, dtype=float)
    colour = np.where(inside[..., None], lit, 0.6 * hair) * (0.35 + 0.65 * shade)
    # Faint strands along the growth direction: stripes across the section's azimuth.
    theta, phi = head.angles(points)
    stripes = 0.9 + 0.1 * np.cos(40.0 * phi * np.sin(np.clip(theta, 1e-3, math.pi)))
    colour = colour * np.where(inside, stripes, 1.0)[..., None]
    image = np.where(on[..., None], colour, np.asarray(options.background_colour, dtype=float))
    return SectionView(head, np.clip(image, 0, 255).astype(np.uint8), n, right, up, options.px_per_m)
