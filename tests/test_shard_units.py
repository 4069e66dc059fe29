"""How conditions are cut into shards: by condition (the default) or seeds first, so that the
conditions meeting the same seeds run together (``piece``), with the same rows either way."""

from __future__ import annotations

import numpy as np
import pytest

from empc_core.config import parse_run_config
from empc_core.shards.run import ExecutionSettings, run_conditions
from empc_core.shards.units import Condition, cut_shards


def layout(shards) -> list[list[tuple[int, int, int]]]:
    return [[(u.condition, u.start, u.stop) for u in s.units] for s in shards]


def conditions(*rollouts: int) -> list[Condition]:
    return [Condition({"c": i}, n, f"c{i}") for i, n in enumerate(rollouts)]


def test_by_condition_each_condition_in_ranges_of_the_shard_size_in_order():
    assert layout(cut_shards(conditions(7, 3, 5), 6, {})) == [
        [(0, 0, 6)], [(0, 6, 7), (1, 0, 3)], [(2, 0, 5)]]


def test_seeds_first_the_same_seeds_of_every_condition_one_after_the_other():
    # pieces of 2: seeds 0-1 of each condition, then 2-3 of each, ...; packed into shards of 6
    assert layout(cut_shards(conditions(7, 3, 5), 6, {}, piece=2)) == [
        [(0, 0, 2), (1, 0, 2), (2, 0, 2)],
        [(0, 2, 4), (1, 2, 3), (2, 2, 4)],
        [(0, 4, 6), (2, 4, 5), (0, 6, 7)]]


@pytest.mark.parametrize("rollouts, size, piece", [((30,) * 51, 256, 5), ((7, 3, 5), 6, 4), ((1, 9), 3, 8)])
def test_every_rollout_once_and_no_shard_over_its_size(rollouts, size, piece):
    shards = cut_shards(conditions(*rollouts), size, {}, piece=piece)
    seen = sorted((u.condition, seed) for s in shards for u in s.units for seed in range(u.start, u.stop))
    assert seen == sorted((i, seed) for i, n in enumerate(rollouts) for seed in range(n))
    assert all(s.rollouts <= size for s in shards) and [s.index for s in shards] == list(range(len(shards)))
    assert all(u.stop - u.start <= min(piece, size) for s in shards for u in s.units)
    assert len({s.name for s in shards}) == len(shards)


def test_a_piece_below_one_is_refused():
    with pytest.raises(ValueError, match="piece must be ≥ 1, got 0"):
        cut_shards(conditions(3), 6, {}, piece=0)


def test_the_rows_are_the_same_seeds_first_or_by_condition(tmp_path):
    runs = [parse_run_config({"domain": {"name": "feeding", "options": {"p_success": p}},
                              "policy": {"name": policy}, "task": {"steps": 6}}, "test").model_dump(mode="json")
            for policy in ("empc", "random", "always_query") for p in (0.6, 0.9)]
    conds = [Condition(run, 5 + i, f"c{i}") for i, run in enumerate(runs)]
    settings = ExecutionSettings(executor="serial", shard_size=8)
    by_condition = run_conditions(conds, tmp_path / "a", "test", "cmd", settings, say=lambda text: None)
    together = run_conditions(conds, tmp_path / "b", "test", "cmd", settings, say=lambda text: None,
                              seeds_together=True)
    assert [r.shape for r in together] == [(5 + i, r.shape[1]) for i, r in enumerate(by_condition)]
    assert all(np.array_equal(a, b) for a, b in zip(by_condition, together))
