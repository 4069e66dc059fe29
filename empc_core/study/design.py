"""Counterbalancing: the order of the conditions by a Williams design, the between-subject
factor (e.g. the plate) crossed with it.

A Williams design is a Latin square balanced for first-order carry-over: every condition comes
in every position equally often, and every condition follows every other equally often. For
``n`` conditions it has ``n`` rows when ``n`` is even and ``2n`` (the square and its mirror)
when ``n`` is odd (Williams 1949).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

__all__ = ["williams_rows", "Assignment", "assign"]


def williams_rows(n: int) -> list[list[int]]:
    """The rows of a Williams design for ``n`` ≥ 1 conditions, each a permutation of
    ``range(n)``: ``n`` rows for even ``n``, ``2n`` for odd ``n``."""
    if n < 1:
        raise ValueError(f"a Williams design needs at least 1 condition, got {n}")
    first = [0]
    low, high = 1, n - 1
    take_low = True
    while len(first) < n:  # 0, 1, n-1, 2, n-2, ...
        first.append(low if take_low else high)
        if take_low:
            low += 1
        else:
            high -= 1
        take_low = not take_low
    rows = [[(c + shift) % n for c in first] for shift in range(n)]
    if n % 2 == 1 and n > 1:
        rows += [list(reversed(row)) for row in rows]
    return rows


@dataclass(frozen=True)
class Assignment:
    """What participant number ``index`` (0, 1, … in order of enrolment) is given.

    Attributes:
        order: the conditions' names in the order this participant meets them.
        between: the level of the between-subject factor (None when the study has none).
        row: the Williams row used.
    """

    index: int
    order: tuple[str, ...]
    between: str | None
    row: int


def assign(index: int, conditions: Sequence[str], levels: Sequence[str] = ()) -> Assignment:
    """Participant ``index``'s order (Williams row ``index mod rows``) and level of the
    between-subject factor. The level is crossed with the rows so that neither is confounded
    with the other: ``level = levels[(index + index // rows) mod L]`` — with two orders and two
    plates, four participants see every (order, plate) pair once, and any number of them has
    both margins within one of equal."""
    if index < 0:
        raise ValueError(f"participant index must be ≥ 0, got {index}")
    rows = williams_rows(len(conditions))
    row = index % len(rows)
    order = tuple(conditions[c] for c in rows[row])
    between = None
    if levels:
        between = levels[(index + index // len(rows)) % len(levels)]
    return Assignment(index=index, order=order, between=between, row=row)
