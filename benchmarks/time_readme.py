"""Time every command of the README's Usage, in its order, as a newcomer runs them: the table of
``docs/cli.md``.

Run from the root of a fresh clone (after ``make venv``)::

    .venv/bin/python benchmarks/time_readme.py --out out/readme_times.md

Each command runs in its own process from the repository root: its wall time, its CPU time
(user + system, with the workers it waited for) and its peak resident memory (``os.wait4``),
and the 1-minute load average just before it. A command with ``--ui`` serves its views until
Ctrl-C: it is timed to the line that says it is done (``run finished``, ``replay: http``), then
sent SIGINT, and the time to its exit is given too (it must exit by itself within 30 s). A
command that needs a LAN address or a person (``--host`` other than loopback, ``--participant``)
is listed as not run: this script never sends anything beyond the loopback interface. The
commands' own outputs go where the README says (``out/``, ignored by git); at the end the
script says whether ``git status`` is still clean. Each command's output (stdout and stderr) is kept in ``out/readme_times/NN.log``. Exits 1 if a
command failed.
"""

from __future__ import annotations

import argparse
import os
import re
import shlex
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

__all__ = ["usage_commands", "main"]

#: A line a ``--ui`` command prints once its work is done and only its views are left.
_DONE = re.compile(r"^(run finished|replay: http)")
_LOOPBACK = ("127.", "localhost", "::1")


def usage_commands(readme: Path) -> list[tuple[str, str]]:
    """The README's Usage commands in order: (command, its comment). A line that starts with
    blanks and ``#`` continues the comment of the line before."""
    text = readme.read_text(encoding="utf-8")
    section = text.split("\n## Usage", 1)[1].split("\n## ", 1)[0]
    block = section.split("```sh\n", 1)[1].split("```", 1)[0]
    commands: list[tuple[str, str]] = []
    for line in block.splitlines():
        if not line.strip():
            continue
        if line.lstrip().startswith("#") and commands:
            cmd, note = commands[-1]
            commands[-1] = (cmd, (note + " " + line.strip().lstrip("#").strip()).strip())
            continue
        cmd, _, note = line.partition("  #")
        commands.append((cmd.strip(), note.strip().lstrip("#").strip()))
    return commands


def _why_not(argv: list[str]) -> str | None:
    """Why a command is not run here (None: it is)."""
    if "--participant" in argv:
        return "a person on the tablet"
    if "--host" in argv:
        host = argv[argv.index("--host") + 1]
        if not host.startswith(_LOOPBACK):
            return f"needs this machine's LAN address ({host}) and a tablet on that network"
    return None


def _run(argv: list[str], ui: bool, log: Path | None = None) -> dict:
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            bufsize=1, start_new_session=True)
    done_at: list[tuple[float, str]] = []  # (when, the line that said the work was done)
    tail: list[str] = []

    def read() -> None:
        sink = log.open("w", encoding="utf-8") if log is not None else None
        for line in proc.stdout:
            if sink is not None:
                sink.write(line)
                sink.flush()
            tail.append(line.rstrip("\n"))
            del tail[:-20]
            found = _DONE.match(line) if ui and not done_at else None
            if found:
                done_at.append((time.perf_counter() - t0, found.group(1)))
                os.kill(proc.pid, signal.SIGINT)
        if sink is not None:
            sink.close()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()

    def reaped(block: bool):  # (os.wait4 reaps the process and gives its CPU time and peak memory)
        pid, status, usage = os.wait4(proc.pid, 0 if block else os.WNOHANG)
        return (status, usage) if pid else None

    ended = None
    if ui:
        while not done_at and ended is None:
            ended = reaped(False) or time.sleep(0.05)
        deadline = time.perf_counter() + 30
        while ended is None and time.perf_counter() < deadline:
            ended = reaped(False) or time.sleep(0.05)
        if ended is None:
            os.killpg(proc.pid, signal.SIGKILL)
    status, usage = ended or reaped(True)
    proc.returncode = os.waitstatus_to_exitcode(status)
    wall = time.perf_counter() - t0
    reader.join(5)
    return {"wall": wall, "done": done_at[0] if done_at else None, "cpu": usage.ru_utime + usage.ru_stime,
            "rss_mb": usage.ru_maxrss / 1024, "load": load, "code": proc.returncode, "tail": tail}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="also write the table there (Markdown)")
    parser.add_argument("--only", type=int, nargs="*", help="the rows to run (1-based; default all)")
    parser.add_argument("--logs", type=Path, default=ROOT / "out" / "readme_times",
                        help="each command's output goes to NN.log there (default out/readme_times/)")
    args = parser.parse_args(argv)
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    rows = ["| # | command | wall time | CPU | peak memory | load | note |", "|---|---|---|---|---|---|---|"]
    failed = 0
    for i, (cmd, note) in enumerate(usage_commands(ROOT / "README.md"), 1):
        if args.only and i not in args.only:
            continue
        argv_ = shlex.split(cmd)
        why = _why_not(argv_)
        if why:
            rows.append(f"| {i} | `{cmd}` | not run | | | | {why} |")
            print(rows[-1], flush=True)
            continue
        ui = "--ui" in argv_
        args.logs.mkdir(parents=True, exist_ok=True)
        r = _run(argv_, ui, args.logs / f"{i:02d}.log")
        ok = r["code"] in ((0, 130) if ui else (0,))  # (Ctrl-C after the work: either is the operator's)
        if not ok:
            failed += 1
            print("\n".join(r["tail"]), file=sys.stderr)
        wall = (f"{r['done'][0]:.1f} s to `{r['done'][1]}`, {r['wall']:.1f} s with Ctrl-C"
                if ui and r["done"] is not None else f"{r['wall']:.2f} s")
        status = "" if ok else f"**exit {r['code']}** "
        rows.append(f"| {i} | `{cmd}` | {wall} | {r['cpu']:.1f} s | {r['rss_mb']:.0f} MB | {r['load']:.1f} | "
                    f"{status}{note} |")
        print(rows[-1], flush=True)
    dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain"], capture_output=True,
                           text=True).stdout.strip()
    footer = f"\nAt `{commit}`; `git status` after: {'clean' if not dirty else 'NOT clean: ' + dirty}."
    print(footer)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        tmp = args.out.with_suffix(".tmp")
        tmp.write_text("\n".join(rows) + "\n" + footer + "\n", encoding="utf-8")
        os.replace(tmp, args.out)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
