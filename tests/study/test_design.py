"""Williams designs and the counterbalancing of participants."""

from collections import Counter
from itertools import permutations

import pytest

from empc_core.study.design import assign, balance_note, block_size, cell_counts, level_step, williams_rows


@pytest.mark.parametrize("n", range(2, 9))
def test_williams_rows_are_balanced_for_position_and_first_order_carry_over(n):
    rows = williams_rows(n)
    assert len(rows) == (n if n % 2 == 0 else 2 * n)
    assert all(sorted(row) == list(range(n)) for row in rows)
    reps = len(rows) // n
    for position in range(n):  # every condition in every position equally often
        assert Counter(row[position] for row in rows) == {c: reps for c in range(n)}
    pairs = Counter((row[i], row[i + 1]) for row in rows for i in range(n - 1))
    assert set(pairs) == set(permutations(range(n), 2))  # every condition follows every other ...
    assert set(pairs.values()) == {reps}  # ... equally often


def test_williams_rows_for_two_and_four_conditions_by_hand():
    assert williams_rows(2) == [[0, 1], [1, 0]]
    assert williams_rows(4) == [[0, 1, 3, 2], [1, 2, 0, 3], [2, 3, 1, 0], [3, 0, 2, 1]]
    assert williams_rows(1) == [[0]]
    with pytest.raises(ValueError):
        williams_rows(0)


@pytest.mark.parametrize("participants", [10, 11])
def test_order_and_plate_are_counterbalanced_and_crossed(participants):
    got = [assign(i, ["WorkloadAware", "E-MPC"], ["thanksgiving", "fruit_salad"]) for i in range(participants)]
    orders = Counter(a.order for a in got)
    plates = Counter(a.between for a in got)
    cells = Counter((a.order, a.between) for a in got)
    assert max(orders.values()) - min(orders.values()) <= 1
    assert max(plates.values()) - min(plates.values()) <= 1
    assert len(cells) == 4 and max(cells.values()) - min(cells.values()) <= 1  # order not confounded with plate
    assert [a.order[0] for a in got[:4]] == ["WorkloadAware", "E-MPC", "WorkloadAware", "E-MPC"]
    assert [a.between for a in got[:4]] == ["thanksgiving", "fruit_salad", "fruit_salad", "thanksgiving"]


def test_three_conditions_cycle_through_six_orders():
    got = [assign(i, ["A", "B", "C"]) for i in range(6)]
    assert len({a.order for a in got}) == 6 and all(a.between is None for a in got)


@pytest.mark.parametrize("n_conditions,n_levels", [(2, 2), (2, 3), (3, 2), (2, 6), (4, 5), (3, 4), (5, 3), (1, 4)])
def test_every_order_row_and_level_cell_occurs_once_per_complete_block(n_conditions, n_levels):
    conditions = [f"C{c}" for c in range(n_conditions)]
    levels = [f"L{k}" for k in range(n_levels)]
    size = block_size(n_conditions, n_levels)
    rows = len(williams_rows(n_conditions))
    assert size == rows * n_levels
    for blocks in (1, 2, 3):
        got = [assign(i, conditions, levels) for i in range(blocks * size)]
        cells = Counter((a.row, a.between) for a in got)
        assert set(cells) == {(r, lv) for r in range(rows) for lv in levels}  # no level left out of any row
        assert set(cells.values()) == {blocks}
        assert [a.block for a in got] == [i // size for i in range(blocks * size)]
        assert all(a.block_size == size for a in got)
        assert balance_note(cell_counts([(a.order, a.between) for a in got], conditions, levels), size) is None


def test_two_conditions_and_three_plates_by_hand():
    # R = 2 rows, L = 3: the step is 1 (3 is not coprime to 3); participants 1-6 fill the block
    got = [assign(i, ["A", "B"], ["p", "q", "r"]) for i in range(6)]
    assert [(a.order[0], a.between) for a in got] == [("A", "p"), ("B", "q"), ("A", "q"), ("B", "r"), ("A", "r"),
                                                      ("B", "p")]


def test_the_shipped_two_by_two_assignment_is_the_earlier_rule():
    # earlier versions: level = levels[(i + i // rows) mod L]; kept wherever it balanced (step rows + 1)
    for conditions, levels in ((["WorkloadAware", "E-MPC"], ["thanksgiving", "fruit_salad"]),
                               (["A", "B", "C"], ["x", "y", "z", "w"]), (["A", "B", "C", "D"], ["x", "y", "z"])):
        rows = len(williams_rows(len(conditions)))
        assert level_step(rows, len(levels)) == rows + 1
        for i in range(200):
            assert assign(i, conditions, levels).between == levels[(i + i // rows) % len(levels)]


def test_an_n_that_cannot_balance_is_named():
    conditions, levels = ["WorkloadAware", "E-MPC"], ["thanksgiving", "fruit_salad"]
    got = [assign(i, conditions, levels) for i in range(10)]
    note = balance_note(cell_counts([(a.order, a.between) for a in got], conditions, levels), 4)
    assert note == ("10 participants are not balanced over the 4 (order, level) cells: 2 cells have 3 "
                    "(E-MPC→WorkloadAware on fruit_salad; WorkloadAware→E-MPC on thanksgiving), 2 have fewer, down to 2 "
                    "(E-MPC→WorkloadAware on thanksgiving; WorkloadAware→E-MPC on fruit_salad); a complete block is 4 "
                    "participants: 2 more fill these cells up to 3 each")
    # a multiple of the block size that is still unbalanced: the assignments are not the design's
    skewed = [(("WorkloadAware", "E-MPC"), "thanksgiving")] * 2 + [(("E-MPC", "WorkloadAware"), "fruit_salad")] * 2
    assert "not the design's" in balance_note(cell_counts(skewed, conditions, levels), 4)
