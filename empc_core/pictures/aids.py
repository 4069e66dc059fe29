"""What lets a person answer a drawing without pointing precisely: numbered candidate points on
the picture and named directions for an angle.

A domain proposes them through optional fields of a drawing's
:class:`~empc_core.domain.QueryRequest` (image pixels as everywhere: ``(0, 0)`` the top-left
corner, ``x`` right, ``y`` down [px]; angles 0 along ``+x``, counter-clockwise on the screen
[rad]):

* ``fields["candidates"]``: ``[[x, y], ...]``, 1 to :data:`MAX_CANDIDATES` points inside the
  picture, numbered 1, 2, … on the screen in this order. Choosing one places a point there, as
  a tap would. A drawing without candidates gets a 3 × 3 grid of spots over the picture
  (:func:`grid_candidates`), so that a switch user is never stuck.
* ``fields["directions"]``: ``[{"label": "Up and down", "angle": rad}, ...]``, 1 to
  :data:`MAX_DIRECTIONS` named directions for the angle; without it, the compass directions
  within the angle's range (:data:`COMPASS`).
* ``fields["angle_prompt"]``: the words above the directions ("Which way should the fork's
  tines point?"); default "Which way should it point?".
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["MAX_CANDIDATES", "MAX_DIRECTIONS", "COMPASS", "ANGLE_PROMPT", "aid_problem", "candidates",
           "grid_candidates", "directions"]

MAX_CANDIDATES = 12
MAX_DIRECTIONS = 8
ANGLE_PROMPT = "Which way should it point?"

# (angle [rad], words): the eight directions of the screen, counter-clockwise from the right.
COMPASS: tuple[tuple[float, str], ...] = (
    (0.0, "Right"), (math.pi / 4, "Up and to the right"), (math.pi / 2, "Up"), (3 * math.pi / 4, "Up and to the left"),
    (math.pi, "Left"), (-3 * math.pi / 4, "Down and to the left"), (-math.pi / 2, "Down"),
    (-math.pi / 4, "Down and to the right"))


def _finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def aid_problem(fields: dict[str, Any], size: tuple[int, int]) -> str | None:
    """What is wrong with a drawing's ``candidates``, ``directions`` or ``angle_prompt`` in
    ``fields`` for a picture of ``size = (width, height)`` [px]; None when they are fine or absent."""
    width, height = size
    given = fields.get("candidates")
    if given is not None:
        if not isinstance(given, (list, tuple)) or not 1 <= len(given) <= MAX_CANDIDATES:
            return (f"fields['candidates'] must be a list of 1 to {MAX_CANDIDATES} points [[x, y], ...] in image "
                    f"pixels, got {given!r:.80}")
        for point in given:
            if not (isinstance(point, (list, tuple)) and len(point) == 2 and all(_finite(c) for c in point)):
                return f"fields['candidates'] holds {point!r}; each candidate is [x, y] in image pixels"
            if not (0 <= point[0] <= width and 0 <= point[1] <= height):
                return (f"fields['candidates'] holds {list(point)}, outside the {width} x {height} px picture "
                        f"(x in [0, {width}], y in [0, {height}])")
    named = fields.get("directions")
    if named is not None:
        if not fields.get("angle"):
            return "fields['directions'] is given but the drawing asks for no angle (fields['angle'])"
        if not isinstance(named, (list, tuple)) or not 1 <= len(named) <= MAX_DIRECTIONS:
            return (f"fields['directions'] must be a list of 1 to {MAX_DIRECTIONS} directions "
                    f"[{{'label': str, 'angle': rad}}, ...], got {named!r:.80}")
        for d in named:
            if not (isinstance(d, dict) and isinstance(d.get("label"), str) and d["label"].strip()
                    and _finite(d.get("angle"))):
                return f"fields['directions'] holds {d!r}; each direction is {{'label': words, 'angle': rad}}"
    prompt = fields.get("angle_prompt")
    if prompt is not None and not (isinstance(prompt, str) and prompt.strip()):
        return f"fields['angle_prompt'] must be words (a non-empty string), got {prompt!r}"
    return None


def grid_candidates(size: tuple[int, int]) -> list[list[float]]:
    """A 3 × 3 grid of spots at 1/6, 1/2 and 5/6 of the picture's width and height [px], row by
    row from the top left."""
    width, height = size
    return [[round(width * fx, 1), round(height * fy, 1)] for fy in (1 / 6, 1 / 2, 5 / 6) for fx in (1 / 6, 1 / 2, 5 / 6)]


def candidates(fields: dict[str, Any], size: tuple[int, int]) -> tuple[list[list[float]], str]:
    """The candidate points shown [px] and where they come from (``"domain"`` or ``"grid"``)."""
    given = fields.get("candidates")
    if given:
        return [[float(x), float(y)] for x, y in given], "domain"
    return grid_candidates(size), "grid"


def directions(fields: dict[str, Any], low: float, high: float) -> list[dict[str, Any]]:
    """The named directions of an angle in ``[low, high]`` [rad]: the domain's, or the compass
    directions in that range."""
    named = fields.get("directions")
    if named:
        return [{"label": str(d["label"]).strip(), "angle": float(d["angle"])} for d in named]
    eps = 1e-9
    return [{"label": words, "angle": angle} for angle, words in COMPASS if low - eps <= angle <= high + eps]
