"""The one Markdown table helper (empc_core/tables.py)."""

import pytest

from empc_core import tables


def test_a_table_is_its_header_the_rule_and_one_line_per_row():
    assert tables.table(["a", "b"], [[1, "x"], ["", 2.5]]) == ["| a | b |", "|---|---|", "| 1 | x |", "|  | 2.5 |"]
    assert tables.head(("only",)) == ["| only |", "|---|"]
    assert tables.row([]) == "|  |"


def test_a_row_of_another_width_is_refused_naming_it():
    with pytest.raises(ValueError, match=r"table row 1: 1 cells under a header of 2: \['x'\]"):
        tables.table(["a", "b"], [[1, 2], ["x"]])
