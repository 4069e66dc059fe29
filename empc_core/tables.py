"""Markdown tables, the one way the reports, the monitor and the study write them.

``| a | b |``, then ``|---|---|``, then one line per row; a cell is written as ``str(cell)``
(format numbers before), an empty one as nothing between its bars.
"""

from __future__ import annotations

from typing import Any, Iterable, Sequence

__all__ = ["row", "head", "table"]


def row(cells: Iterable[Any]) -> str:
    """One line of a table: ``| c1 | c2 | … |``."""
    return "| " + " | ".join(str(c) for c in cells) + " |"


def head(header: Sequence[Any]) -> list[str]:
    """A table's first two lines: its header and the rule under it (one ``---`` per column)."""
    return [row(header), "|" + "---|" * len(header)]


def table(header: Sequence[Any], rows: Iterable[Sequence[Any]]) -> list[str]:
    """A table's lines: :func:`head`, then one :func:`row` per row; a row with another number of
    cells than the header is refused (``ValueError`` naming it)."""
    lines = head(header)
    for i, cells in enumerate(rows):
        cells = list(cells)
        if len(cells) != len(header):
            raise ValueError(f"table row {i}: {len(cells)} cells under a header of {len(header)}: {cells!r}")
        lines.append(row(cells))
    return lines
