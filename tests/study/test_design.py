"""Williams designs and the counterbalancing of participants."""

from collections import Counter
from itertools import permutations

import pytest

from empc_core.study.design import assign, williams_rows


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
