"""The progress bar of the commands that run many rollouts moves inside long shards, and
counting never changes a result."""

from __future__ import annotations

import time

import pytest

from empc_core.cli import main
from empc_core.executors import map_ordered
from empc_core.shards.progress import RolloutNotes, rollouts_noted

from .test_sweep import digests, write_sweep


def test_notes_count_rollouts_and_only_where_the_folder_exists(tmp_path):
    notes = RolloutNotes(str(tmp_path / "0.txt"), every=0.0)
    for _ in range(3):
        notes.done()
    notes.done(4)
    assert rollouts_noted(tmp_path / "0.txt") == 7
    (tmp_path / "1.txt").write_text("5\n2")  # a line still being written is not counted yet
    assert rollouts_noted(tmp_path / "1.txt") == 5
    assert rollouts_noted(tmp_path / "none.txt") == 0
    elsewhere = RolloutNotes(str(tmp_path / "missing" / "0.txt"), every=0.0)  # e.g. a worker on another machine
    elsewhere.done(3)
    elsewhere.flush()
    assert not (tmp_path / "missing").exists()
    slow = RolloutNotes(str(tmp_path / "2.txt"), every=3600.0)
    slow.done(2)
    assert rollouts_noted(tmp_path / "2.txt") == 0  # kept until the next flush
    slow.flush()
    assert rollouts_noted(tmp_path / "2.txt") == 2


def _slow(item: int) -> int:
    time.sleep(1.6)
    return item


def test_the_bar_shows_what_is_done_inside_an_item_still_running(capsys):
    assert map_ordered(_slow, [7], "serial", progress="work", weights=[10], partial=lambda: 3) == [7]
    err = capsys.readouterr().err
    assert "3/10" in err and "10/10" in err  # inside the item, then its end


@pytest.mark.subprocess
def test_a_sweep_with_the_bar_writes_the_same_bytes_as_without(tmp_path, capsys):
    path = write_sweep(tmp_path)
    for name, extra in (("quiet", ["--no-progress"]), ("bar", [])):
        assert main(["sweep", str(path), "--out", str(tmp_path / name), "--executor", "process", "--shard-size", "4",
                     *extra]) == 0
    assert "sweep: 4 points × 3" in capsys.readouterr().err
    assert digests(tmp_path / "bar") == digests(tmp_path / "quiet")
