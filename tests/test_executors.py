"""Executors: a registered kind; results in the items' order whatever finishes first; a failing
task named with its index; BLAS pinned in workers; and `empc reproduce --rollouts 2` (the paper's study on a
smaller grid) writing byte-identical CSVs with `serial`, `process` (1 and 2 workers) and `dask`
(a local cluster of 2 workers, started here)."""

from __future__ import annotations

import hashlib
import json
import os
import time
from pathlib import Path

import pytest

from empc_core.cli import main
from empc_core.errors import ConfigError, RegistryError
from empc_core.executors import BLAS_THREAD_VARIABLES, ExecutorOptions, TaskFailed, map_ordered, open_executor
from empc_core.plugins import get_registry

ROOT = Path(__file__).resolve().parents[1]


def slow_square(x: int) -> int:
    """Later items finish first: a pool hands results back out of order."""
    time.sleep(0.02 * (5 - x % 5))
    return x * x


def fails_at_three(x: int) -> int:
    if x == 3:
        raise ValueError(f"no {x}")
    return x


def blas_environment(_: int) -> dict[str, str | None]:
    return {name: os.environ.get(name) for name in BLAS_THREAD_VARIABLES}


def test_the_built_in_executors_are_a_registered_kind():
    reg = get_registry()
    assert {"serial", "process", "dask"} <= set(reg.names("executor"))
    assert reg.get("executor", "process").plugin == "empc"
    with pytest.raises(RegistryError, match=r"unknown executor 'gpu'; registered executors: dask, process, serial"):
        with open_executor("gpu"):
            pass


def test_a_plugin_executor_is_used_by_name():
    from empc_core.executors.serial import SerialExecutor

    class Counting(SerialExecutor):
        name = "counting"
        calls = 0

        def run(self, fn, items):
            Counting.calls += len(items)
            yield from super().run(fn, items)

    reg = get_registry()
    reg.add("executor", "counting", Counting, "acme-cluster")
    try:
        assert map_ordered(abs, [-1, -2], "counting") == [1, 2] and Counting.calls == 2
    finally:
        reg._entries["executor"].pop("counting")


@pytest.mark.parametrize("name, workers", [("serial", 1), pytest.param("process", 1, marks=pytest.mark.subprocess),
                                           pytest.param("process", 2, marks=pytest.mark.subprocess)])
def test_results_come_back_in_the_items_order(name, workers):
    seen = []
    assert map_ordered(slow_square, list(range(10)), name, workers=workers,
                       on_result=lambda i, r: seen.append(i)) == [x * x for x in range(10)]
    assert sorted(seen) == list(range(10))


@pytest.mark.subprocess
def test_results_come_back_in_the_items_order_on_dask(cluster):
    assert map_ordered(slow_square, list(range(10)), "dask", scheduler=cluster) == [x * x for x in range(10)]


@pytest.mark.parametrize("name, workers", [("serial", 1), pytest.param("process", 2, marks=pytest.mark.subprocess)])
def test_a_failing_task_is_named_and_what_finished_before_is_handed_over(name, workers):
    done = {}
    with pytest.raises(TaskFailed) as err:
        map_ordered(fails_at_three, list(range(6)), name, workers=workers, on_result=done.__setitem__)
    assert err.value.index == 3 and err.value.error == "ValueError: no 3"
    assert "fails_at_three" in err.value.where  # the worker's traceback
    assert {0, 1, 2} <= set(done) and 3 not in done and all(done[i] == i for i in done)


@pytest.mark.subprocess
def test_a_failing_task_on_dask_is_named(cluster):
    with pytest.raises(TaskFailed) as err:
        map_ordered(fails_at_three, list(range(6)), "dask", scheduler=cluster)
    assert err.value.index == 3 and err.value.error == "ValueError: no 3"


@pytest.mark.subprocess
def test_process_workers_run_with_one_blas_thread():
    for env in map_ordered(blas_environment, [0, 1], "process", workers=2):
        assert set(env.values()) == {"1"}


def gc_threshold(_: int) -> tuple[int, int, int]:
    import gc

    return gc.get_threshold()


@pytest.mark.subprocess
def test_process_workers_collect_garbage_as_a_batch_does_and_the_caller_is_left_alone():
    import gc

    from empc_core.executors.process import WORKER_GC_THRESHOLD

    here = gc.get_threshold()
    assert [t[0] for t in map_ordered(gc_threshold, [0, 1], "process", workers=1)] == [WORKER_GC_THRESHOLD] * 2
    assert gc.get_threshold() == here


@pytest.mark.subprocess
def test_dask_workers_run_with_one_blas_thread(cluster):
    for env in map_ordered(blas_environment, [0, 1], "dask", scheduler=cluster):
        assert env["OMP_NUM_THREADS"] == env["OPENBLAS_NUM_THREADS"] == env["MKL_NUM_THREADS"] == "1"


def test_options_an_executor_cannot_use_are_refused_plainly():
    with pytest.raises(ConfigError, match="the serial executor runs in this process; give --workers 1"):
        get_registry().create("executor", "serial", ExecutorOptions(workers=2))
    with pytest.raises(ConfigError, match="--scheduler is for --executor dask"):
        get_registry().create("executor", "process", ExecutorOptions(scheduler="tcp://127.0.0.1:1"))


def test_the_commands_refuse_a_scheduler_without_dask(tmp_path, capsys):
    assert main(["reproduce", "--out", str(tmp_path / "o"), "--rollouts", "1", "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert "--scheduler tcp://127.0.0.1:1: only --executor dask joins a scheduler" in capsys.readouterr().err


def digests(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.glob("*.csv"))}


@pytest.mark.timeout(600)
@pytest.mark.subprocess
def test_reproduce_writes_the_same_bytes_on_every_executor(tmp_path, cluster, small_paper_study):
    # 208 rollouts in shards of at most 30: 7 shards, so each of two workers runs several and
    # their results come back out of order; the byte identity does not depend on the grid's size
    study = small_paper_study
    runs = {"serial": ["--executor", "serial"], "process1": ["--executor", "process", "--workers", "1"],
            "process2": ["--executor", "process", "--workers", "2", "--shard-size", "30"],
            "dask2": ["--executor", "dask", "--scheduler", cluster, "--shard-size", "30"]}
    outputs = {}
    for name, options in runs.items():
        out = tmp_path / name
        assert main(["reproduce", "--out", str(out), "--config", str(study), "--rollouts", "2", "--no-progress",
                     *options]) == 0
        outputs[name] = digests(out)
    shards = json.loads((tmp_path / "process2" / ".shards" / "RUN.json").read_text(encoding="utf-8"))["shards"]
    assert shards >= 4, shards  # at least two shards per worker
    assert len(outputs["serial"]) == 9  # the eight tables and figures, and the tuning table
    for name, found in outputs.items():
        assert found == outputs["serial"], name
    assert "--executor dask --scheduler" in (tmp_path / "dask2" / "report.md").read_text(encoding="utf-8")


def worker_pid(_: int) -> int:
    return os.getpid()


@pytest.mark.subprocess
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the worker's state from /proc")
def test_a_process_worker_exits_when_its_command_is_killed(tmp_path):
    import signal
    import subprocess
    import sys

    script = tmp_path / "command.py"
    script.write_text(
        "import sys, time\n"
        "from empc_core.executors import open_executor\n"
        "sys.path.insert(0, sys.argv[1])\n"
        "from test_executors import worker_pid\n"
        "if __name__ == '__main__':\n"
        "    with open_executor('process', 1) as ex:\n"
        "        print(next(ex.run(worker_pid, [0]))[1], flush=True)\n"
        "        time.sleep(60)\n", encoding="utf-8")
    proc = subprocess.Popen([sys.executable, str(script), str(Path(__file__).parent)], stdout=subprocess.PIPE,
                            text=True, cwd=ROOT)
    worker = int(proc.stdout.readline())
    proc.send_signal(signal.SIGKILL)  # the pool is never shut down; the worker waits for work
    proc.wait(10)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            with open(f"/proc/{worker}/stat", encoding="utf-8") as fh:
                if fh.read().split(") ")[1].startswith("Z"):
                    break  # exited, waiting to be reaped
        except FileNotFoundError:
            break
        time.sleep(0.05)
    else:
        os.kill(worker, signal.SIGKILL)
        pytest.fail("the orphaned worker was still running 10 s after its command was killed")
