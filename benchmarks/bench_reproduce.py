"""How long ``empc reproduce --rollouts N --executor serial`` takes, before and after a change.

Runs the command in a fresh process for the working tree and, with ``--before COMMIT``, for
that commit (``git archive`` into a temporary folder, put first on ``PYTHONPATH`` with its
plugins, so both use the same installed packages), one right after the other (with
``--repeat K``, K times over, interleaved). Prints per run the wall time, the CPU time of the
command's process and the load average before and after, then the fastest of each code, and
compares every CSV of the first run of each code byte for byte: a change that makes the study
cheaper must not change a number of it.

Each run writes into a new folder, so no shard of an earlier run is reused (a run that resumes
is not comparable).

Run from the repository root::

    .venv/bin/python benchmarks/bench_reproduce.py --rollouts 30 --before 544973c
"""

from __future__ import annotations

import argparse
import filecmp
import os
import resource
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[1]
PLUGINS = ("plugins/feeding", "plugins/hair_grooming", "plugins/assembly")


def archive(commit: str, into: Path) -> Path:
    """The tree of ``commit`` unpacked under ``into``."""
    into.mkdir(parents=True)
    tar = into.with_suffix(".tar")
    subprocess.run(["git", "-C", str(_ROOT), "archive", "--format=tar", "-o", str(tar), commit], check=True)
    with tarfile.open(tar) as t:
        t.extractall(into, filter="data")
    tar.unlink()
    return into


def run(source: Path, out: Path, rollouts: int) -> tuple[float, float, str]:
    """Wall and CPU time [s] of one reproduce with the code at ``source``, and the load averages."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(source)] + [str(source / p) for p in PLUGINS])
    cmd = [sys.executable, "-m", "empc_core.cli", "reproduce", "--out", str(out), "--rollouts", str(rollouts),
           "--no-progress", "--executor", "serial"]
    load = os.getloadavg()[0]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL, cwd=str(source))
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, f"load {load:.1f} -> {os.getloadavg()[0]:.1f}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rollouts", type=int, default=30)
    parser.add_argument("--before", help="a commit to time first (default: the working tree alone)")
    parser.add_argument("--repeat", type=int, default=1, help="runs of each code, interleaved; the fastest is kept")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench_reproduce_") as tmp:
        codes = [("now", _ROOT)]
        if args.before:
            codes.insert(0, (f"before ({args.before})", archive(args.before, Path(tmp) / "before")))
        times: dict[str, list[tuple[float, float]]] = {label: [] for label, _ in codes}
        first: dict[str, Path] = {}
        for k in range(args.repeat):
            for label, source in codes:
                out = Path(tmp) / f"out_{len(first)}_{k}_{label.split()[0]}"
                wall, cpu, load = run(source, out, args.rollouts)
                first.setdefault(label, out)
                times[label].append((wall, cpu))
                print(f"{label}: reproduce --rollouts {args.rollouts} --executor serial: "
                      f"{wall:.2f} s wall, {cpu:.2f} s CPU ({load})", flush=True)
        for label, ts in times.items():
            print(f"{label}: fastest of {len(ts)}: {min(t[0] for t in ts):.2f} s wall, "
                  f"{min(t[1] for t in ts):.2f} s CPU")
        if len(first) == 2:
            a, b = first.values()
            names = sorted(p.name for p in a.glob("*.csv"))
            differ = [n for n in names if not (b / n).exists() or not filecmp.cmp(a / n, b / n, shallow=False)]
            print(f"CSVs: {len(names)} compared byte for byte, "
                  + ("all identical" if not differ else f"DIFFERENT: {', '.join(differ)}"))
            return 1 if differ else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
