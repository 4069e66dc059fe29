"""Time an ``empc`` command at a base commit and in the working tree, interleaved, and compare
every CSV it writes byte for byte (the machinery of ``bench_compare.py`` and
``bench_robustness.py``; ``bench_reproduce.py`` does the same for ``reproduce``).

The base commit is unpacked with ``git archive`` into a temporary folder and put first on
``PYTHONPATH`` with its plugins, so both codes use the same installed packages. Each run is a
fresh process writing into a new folder (nothing resumed); it is timed by wall clock, and
``os.wait4`` gives the CPU time and the peak resident memory of that process and the workers it
waited for. The 1-minute load average before and after each run is printed: the machine is
shared, so only runs close in time compare, which is why the two codes alternate.
"""

from __future__ import annotations

import filecmp
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path
from typing import Callable

ROOT = Path(__file__).resolve().parents[1]
PLUGINS = ("plugins/feeding", "plugins/hair_grooming", "plugins/assembly")

__all__ = ["ROOT", "archive", "run_empc", "compare_csvs", "before_after"]


def archive(commit: str, into: Path) -> Path:
    """The tree of ``commit`` unpacked under ``into``."""
    into.mkdir(parents=True)
    tar = into.with_suffix(".tar")
    subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", "-o", str(tar), commit], check=True)
    with tarfile.open(tar) as t:
        t.extractall(into, filter="data")
    tar.unlink()
    return into


def run_empc(source: Path, args: list[str]) -> dict[str, float | str]:
    """``empc ARGS`` with the code at ``source``: wall [s], CPU [s] (user + system, with the
    workers it waited for), peak RSS [MB] and the load averages before and after."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(source)] + [str(source / p) for p in PLUGINS])
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "empc_core.cli", *args], env=env, cwd=str(source),
                            stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"empc {' '.join(args)} exited {proc.returncode} (code at {source})")
    return {"wall": wall, "cpu": usage.ru_utime + usage.ru_stime, "rss_mb": usage.ru_maxrss / 1024,
            "load": f"load {load:.1f} -> {os.getloadavg()[0]:.1f}"}


def compare_csvs(a: Path, b: Path) -> tuple[list[str], list[str]]:
    """The CSV names of ``a`` and those of them that ``b`` lacks or holds with other bytes."""
    names = sorted(p.name for p in a.glob("*.csv"))
    differ = [n for n in names if not (b / n).exists() or not filecmp.cmp(a / n, b / n, shallow=False)]
    return names, differ


def before_after(name: str, args_for: Callable[[Path], list[str]], before: str | None, repeat: int,
                 per: tuple[int, str] | None = None, after: str | None = None) -> int:
    """Run ``empc`` with ``args_for(out_dir)`` ``repeat`` times per code, the base commit
    ``before`` (if given) and the working tree alternating; print each run, the fastest of each
    code, their ratio and ``per`` = (count, unit) costs; compare every CSV of the first run of
    each code. ``after``: a commit to time instead of the working tree. Returns 1 when a CSV
    differs, else 0."""
    with tempfile.TemporaryDirectory(prefix=f"bench_{name.split()[0]}_") as tmp:
        codes = [("now", ROOT)] if not after else [(f"after ({after})", archive(after, Path(tmp) / "after"))]
        if before:
            codes.insert(0, (f"before ({before})", archive(before, Path(tmp) / "before")))
        runs: dict[str, list[dict]] = {label: [] for label, _ in codes}
        first: dict[str, Path] = {}
        for k in range(repeat):
            for label, source in codes:
                out = Path(tmp) / f"out_{k}_{label.split()[0]}"
                r = run_empc(source, args_for(out))
                first.setdefault(label, out)
                runs[label].append(r)
                print(f"{label}: {name}: {r['wall']:.2f} s wall, {r['cpu']:.2f} s CPU, peak {r['rss_mb']:.0f} MB "
                      f"({r['load']})", flush=True)
        best = {}
        for label, rs in runs.items():
            wall, cpu = min(r["wall"] for r in rs), min(r["cpu"] for r in rs)
            best[label] = (wall, cpu)
            extra = f"; {1e3 * wall / per[0]:.1f} ms wall per {per[1]}" if per else ""
            print(f"{label}: fastest of {len(rs)}: {wall:.2f} s wall, {cpu:.2f} s CPU, peak "
                  f"{max(r['rss_mb'] for r in rs):.0f} MB{extra}")
        if len(best) == 2:
            (wa, ca), (wb, cb) = best.values()
            print(f"before / now: {wa / wb:.2f}x wall, {ca / cb:.2f}x CPU")
            names, differ = compare_csvs(*first.values())
            print(f"CSVs: {len(names)} compared byte for byte, "
                  + ("all identical" if not differ else f"DIFFERENT: {', '.join(differ)}"))
            return 1 if differ or not names else 0
    return 0
