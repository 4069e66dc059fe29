"""Counterbalancing: the order of the conditions by a Williams design, the between-subject
factor (e.g. the plate) crossed with it.

A Williams design is a Latin square balanced for first-order carry-over: every condition comes
in every position equally often, and every condition follows every other equally often. For
``n`` conditions it has ``n`` rows when ``n`` is even and ``2n`` (the square and its mirror)
when ``n`` is odd (Williams 1949).

With ``R`` order rows and ``L`` levels of the between-subject factor, a *complete block* is
``R · L`` consecutive participants (numbers ``b·R·L`` … ``(b+1)·R·L − 1``): in it every
(order row, level) cell occurs exactly once, whatever ``R`` and ``L`` are (:func:`assign`).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from math import gcd
from typing import Sequence

__all__ = ["williams_rows", "Assignment", "assign", "block_size", "level_step", "cell_counts", "balance_note",
           "describe_design", "planned_balance"]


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
        block: the complete block the participant belongs to (0, 1, …).
        block_size: participants per complete block, ``R · L``.
    """

    index: int
    order: tuple[str, ...]
    between: str | None
    row: int
    block: int = 0
    block_size: int = 1


def block_size(n_conditions: int, n_levels: int = 0) -> int:
    """Participants in a complete block: ``R · max(L, 1)``, ``R`` the Williams rows of
    ``n_conditions`` (``n`` for even ``n``, ``2n`` for odd) and ``L`` the levels."""
    return len(williams_rows(n_conditions)) * max(n_levels, 1)


def level_step(rows: int, n_levels: int) -> int:
    """The step ``s`` by which the level moves from one group of ``rows`` participants to the
    next: ``rows + 1`` when it is coprime to ``L`` (the rule of earlier versions, so a study begun
    with it assigns the same), else 1. Either is coprime to ``L``, which is what balances the
    block."""
    return rows + 1 if gcd(rows + 1, n_levels) == 1 else 1


def assign(index: int, conditions: Sequence[str], levels: Sequence[str] = ()) -> Assignment:
    """Participant ``index``'s order and level of the between-subject factor.

    The order is Williams row ``r = index mod R``; the level is ``levels[(r + s·m) mod L]``
    with ``m = (index // R) mod L`` and ``s`` = :func:`level_step` (coprime to ``L``). Within a
    complete block ``m`` takes every value ``0 … L − 1`` once for each row, and ``m ↦ r + s·m``
    is then a bijection of ``Z_L``: every (row, level) cell occurs exactly once per block of
    ``R · L``. With two orders and two plates (``s = 3``), participants 1–4 get (row 0,
    level 0), (1, 1), (0, 1), (1, 0)."""
    if index < 0:
        raise ValueError(f"participant index must be ≥ 0, got {index}")
    rows = williams_rows(len(conditions))
    n_rows = len(rows)
    row = index % n_rows
    order = tuple(conditions[c] for c in rows[row])
    between = None
    if levels:
        n_levels = len(levels)
        m = (index // n_rows) % n_levels
        between = levels[(row + level_step(n_rows, n_levels) * m) % n_levels]
    size = n_rows * max(len(levels), 1)
    return Assignment(index=index, order=order, between=between, row=row, block=index // size, block_size=size)


def cell_counts(assignments: Sequence[tuple[Sequence[str], str | None]], conditions: Sequence[str],
                levels: Sequence[str] = ()) -> Counter:
    """How many of ``assignments`` (each ``(order, level)``) fall in each (order, level) cell
    of the design, every cell of the design present (0 when nobody is in it)."""
    orders = [tuple(conditions[c] for c in row) for row in williams_rows(len(conditions))]
    cells: Counter = Counter({(o, lv): 0 for o in orders for lv in (levels or [None])})
    for order, level in assignments:
        cells[(tuple(order), level)] += 1
    return cells


def _cell_name(cell: tuple[tuple[str, ...], str | None]) -> str:
    order, level = cell
    return "→".join(order) + ("" if level is None else f" on {level}")


def balance_note(cells: Counter, size: int) -> str | None:
    """None when every cell has as many participants; else the imbalance in words, naming the
    cells that have more or fewer and how many more participants complete the block."""
    counts = set(cells.values())
    if len(counts) <= 1:
        return None
    n = sum(cells.values())
    high, low = max(counts), min(counts)
    more = sorted(_cell_name(c) for c, k in cells.items() if k == high)
    fewer = sorted(_cell_name(c) for c, k in cells.items() if k < high)
    need = sum(high - k for k in cells.values())
    text = (f"{n} participants are not balanced over the {len(cells)} (order, level) cells: "
            f"{len(more)} cell{'s have' if len(more) != 1 else ' has'} {high} ({'; '.join(more)}), "
            f"{len(fewer)} ha{'ve' if len(fewer) != 1 else 's'} fewer, down to {low} ({'; '.join(fewer)})")
    if n % size == 0:
        return text + f"; {n} is a multiple of the block size {size}, so some assignments are not the design's"
    return (text + f"; a complete block is {size} participants: {need} more fill{'s' if need == 1 else ''} these cells "
            f"up to {high} each")


def describe_design(conditions: Sequence[str], levels: Sequence[str] = (), key: str | None = None) -> str:
    """The counterbalancing in one line, with the block size: ``2 orders (Williams) × 2 levels
    of domain.options.plate: a complete block is 4 participants``."""
    rows = len(williams_rows(len(conditions)))
    text = f"{rows} order{'s' if rows != 1 else ''} (Williams)"
    if levels:
        text += f" × {len(levels)} level{'s' if len(levels) != 1 else ''}" + (f" of {key}" if key else "")
    return text + f": a complete block is {block_size(len(conditions), len(levels))} participants"


def planned_balance(n: int, conditions: Sequence[str], levels: Sequence[str] = ()) -> str | None:
    """:func:`balance_note` for participants number 0 … ``n`` − 1 as :func:`assign` assigns them."""
    got = [assign(i, conditions, levels) for i in range(n)]
    return balance_note(cell_counts([(a.order, a.between) for a in got], conditions, levels),
                        block_size(len(conditions), len(levels)))
