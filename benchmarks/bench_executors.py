"""How fast the executors run a sweep, and what Dask costs over local processes.

Builds a sweep of ``--points`` × ``--rollouts`` E-MPC rollouts on the paper study's abstract
feeding model (by default 200 points × 100 = 20,000 rollouts: ``user.g_des`` × ``user.tau_w`` ×
``domain.options.p_success``), cuts it into shards as ``empc sweep`` does, then for each
executor and worker count: starts the executor and its workers (timed apart: a Dask
``LocalCluster`` takes a second or two, a process worker a fraction), runs every shard on it,
and checks that the rows are those of the first run, bit for bit. With ``--repeat K`` the list of runs is made K times over, interleaved, and each
figure is the fastest of its K (the least disturbed by whatever else the machine does). Prints
one line per run, the load average before and after, and the ratios the documentation quotes:

* ``dask 2 / dask 1``: the speed-up of two Dask workers over one (wall time of the shards);
* ``dask / process``: the per-rollout time of Dask over local processes with the same workers;
* the same from the CPU time of the whole run (this process and its workers, startup
  included), which other work on the machine disturbs far less than the wall time.

Every executor starts cold: E-MPC remembers its solutions per process, so a second ``serial``
run in the same process is faster than the first (a run that reuses a warm cache is not
comparable).

Run from the repository root: ``.venv/bin/python benchmarks/bench_executors.py [--json]``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np

_ROOT = Path(__file__).resolve().parents[1]
if str(_ROOT) not in sys.path:  # runnable from a checkout without installing
    sys.path.insert(0, str(_ROOT))

from empc_core.config import parse_run_config  # noqa: E402
from empc_core.executors import map_ordered, open_executor  # noqa: E402
from empc_core.experiments.simulation import PAPER_SIMULATION, load_simulation_config  # noqa: E402
from empc_core.shards import Condition, cut_shards, package_versions, run_shard  # noqa: E402
from empc_core.sweep import set_key_path  # noqa: E402

RUNS = (("serial", 1), ("process", 1), ("process", 2), ("dask", 1), ("dask", 2))


def conditions(points: int, rollouts: int) -> list[Condition]:
    """``points`` E-MPC conditions over g_des × tau_w × p_success, ``rollouts`` each, p_success
    varying fastest: E-MPC's problem does not contain p_success, so the five conditions of one
    (g_des, tau_w) meet many of the same problems, and a shard that holds them (5 × 100 rollouts
    with the default --shard-size 500) solves each once (its worker remembers the solutions)."""
    base = load_simulation_config(PAPER_SIMULATION).base
    grid = [(g, w, p) for g in np.round(np.linspace(0.1, 0.9, 10), 2) for w in (0.25, 0.5, 0.75, 1.0)
            for p in (0.6, 0.7, 0.8, 0.9, 1.0)]
    out = []
    for i in range(points):
        g, w, p = grid[i % len(grid)]
        run = json.loads(json.dumps(base))
        set_key_path(run, "user.g_des", float(g) + 1e-3 * (i // len(grid)))  # distinct beyond 200 points
        set_key_path(run, "user.tau_w", w)
        set_key_path(run, "domain.options.p_success", p)
        out.append(Condition(parse_run_config(run, "bench").model_dump(mode="json"), rollouts, f"point {i}"))
    return out


def _cpu() -> float:
    """User + system CPU seconds of this process and of its reaped children."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _cold_cache() -> None:
    """Forget E-MPC's solutions in this process, so that ``serial`` starts as cold as a worker."""
    from empc_core.control import empc

    empc._SOLUTIONS.clear()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=200)
    parser.add_argument("--rollouts", type=int, default=100)
    parser.add_argument("--shard-size", type=int, default=500)
    parser.add_argument("--runs", default=",".join(f"{e}:{w}" for e, w in RUNS),
                        help="executor:workers, comma-separated")
    parser.add_argument("--repeat", type=int, default=1, help="make every run this many times; keep the fastest")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    shards = cut_shards(conditions(args.points, args.rollouts), args.shard_size, package_versions())
    total = sum(s.rollouts for s in shards)
    rows, reference = [], None
    load_before = os.getloadavg()
    for spec in args.runs.split(",") * args.repeat:
        name, workers = spec.split(":")
        _cold_cache()
        cpu0 = _cpu()
        t0 = time.perf_counter()
        with open_executor(name, int(workers)) as executor:
            map_ordered(abs, list(range(int(workers))), executor)  # the workers are up (a pool starts them lazily)
            started = time.perf_counter()
            results = map_ordered(run_shard, shards, executor)
            done = time.perf_counter()
        time.sleep(0.5)  # the workers are reaped, their CPU time counted
        cpu = _cpu() - cpu0
        flat = np.concatenate([part for result in results for part in result])
        if reference is None:
            reference = flat
        same = bool(np.array_equal(flat, reference))
        row = {"executor": name, "workers": int(workers), "rollouts": total, "shards": len(shards),
               "start_s": round(started - t0, 2), "shards_s": round(done - started, 2),
               "us_per_rollout": round(1e6 * (done - started) / total, 1), "cpu_s": round(cpu, 2),
               "cpu_us_per_rollout": round(1e6 * cpu / total, 1), "same_rows": same}
        rows.append(row)
        if not args.json:
            print(f"{name:>8} × {workers}: start {row['start_s']:5.2f} s, {total} rollouts in {len(shards)} shards "
                  f"{row['shards_s']:6.2f} s ({row['us_per_rollout']:.0f} µs per rollout), CPU {row['cpu_s']:.2f} s, "
                  f"rows {'identical' if same else 'DIFFERENT'}", flush=True)
    by: dict[tuple[str, int], float] = {}
    cpu_by: dict[tuple[str, int], float] = {}
    for r in rows:
        key = (r["executor"], r["workers"])
        by[key] = min(by.get(key, float("inf")), r["shards_s"])
        cpu_by[key] = min(cpu_by.get(key, float("inf")), r["cpu_s"])
    load = {"before": [round(x, 2) for x in load_before], "after": [round(x, 2) for x in os.getloadavg()]}
    ratios = {}
    if ("dask", 1) in by and ("dask", 2) in by:
        ratios["dask2_speedup_over_dask1"] = round(by[("dask", 1)] / by[("dask", 2)], 2)
    for w in (1, 2):
        if ("dask", w) in by and ("process", w) in by:
            ratios[f"dask_over_process_{w}_workers"] = round(by[("dask", w)] / by[("process", w)] - 1, 3)
            ratios[f"dask_over_process_{w}_workers_cpu"] = round(cpu_by[("dask", w)] / cpu_by[("process", w)] - 1, 3)
    if args.json:
        print(json.dumps({"runs": rows, "fastest_s": {f"{e}:{w}": t for (e, w), t in by.items()}, "ratios": ratios,
                          "load_average": load}))
    else:
        for (e, w), t in by.items():
            print(f"fastest {e} × {w}: {t:.2f} s ({1e6 * t / total:.0f} µs per rollout)")
        for key, value in ratios.items():
            print(f"{key}: {value}")
        print(f"load average (1, 5, 15 min) before {load['before']}, after {load['after']}")
    return 0 if all(r["same_rows"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
