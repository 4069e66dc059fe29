"""Export time and file size for a 1-hour simulated feeding session, against the JSON Lines log.

The session is ``configs/feeding.yaml`` (the embodied Kinova Gen3, a simulated user) with
``--steps`` task steps (default 120: at the config's 30 s per step, one hour of the model's
time; the simulated run itself takes seconds, so its wall-clock stamps span seconds). It is run
twice through ``empc run``: with ``--log`` alone, and with ``--log --pictures --mcap`` (the
pictures logged and the live recording). Reported for each log: its size; ``empc export`` to
MCAP and to rosbag2 (the median of ``--repeat`` exports in this process, after one untimed
export that loads the libraries; wall and CPU time) and each output's size, with where the
MCAP's bytes go by topic; and the run's wall time with and without the log, the pictures and
the live recording.

Run from the repository root: ``python benchmarks/bench_export.py [--steps N] [--repeat N] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import yaml

_ROOT = Path(__file__).resolve().parents[1]
if str(_ROOT) not in sys.path:  # runnable from a checkout without installing
    sys.path.insert(0, str(_ROOT))

from empc_core.cli import main  # noqa: E402
from empc_core.export import export_log  # noqa: E402


def _size(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file()) if path.is_dir() else path.stat().st_size


def _topic_bytes(path: Path) -> dict[str, int]:
    """Uncompressed message bytes per topic of an MCAP file (where its size goes)."""
    from mcap.reader import make_reader

    sizes: dict[str, int] = {}
    with path.open("rb") as fh:
        for _, channel, message in make_reader(fh).iter_messages(log_time_order=False):
            key = "/events/*" if channel.topic.startswith("/events/") else channel.topic
            sizes[key] = sizes.get(key, 0) + len(message.data)
    return dict(sorted(sizes.items(), key=lambda kv: -kv[1]))


def _timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def _timed_cpu(fn) -> tuple[float, float]:
    """Wall and CPU time of ``fn()`` [s] (CPU time is this process's alone: less moved by a busy
    machine)."""
    wall, cpu = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - wall, time.process_time() - cpu


def measure(steps: int, repeat: int) -> dict:
    out: dict = {"steps": steps, "model_hours": None, "repeat": repeat, "logs": {}}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cfg = yaml.safe_load((_ROOT / "configs" / "feeding.yaml").read_text(encoding="utf-8"))
        cfg["task"] = {**cfg.get("task", {}), "steps": steps}
        config = tmp / "feeding.yaml"
        config.write_text(yaml.safe_dump(cfg), encoding="utf-8")
        seconds_per_step = cfg.get("engagement", {}).get("seconds_per_step", 30.0)
        out["model_hours"] = steps * seconds_per_step / 3600
        for name, flags in (("log only", []), ("with --pictures", ["--pictures"])):
            log = tmp / f"{len(out['logs'])}.jsonl"
            live = tmp / f"{len(out['logs'])}.live.mcap"
            extra = ["--mcap", str(live)] if flags else []
            codes = []
            run_s = _timed(lambda: codes.append(main(["run", str(config), "--log", str(log), "--quiet", *flags, *extra])))
            if codes != [0]:
                raise SystemExit(f"empc run {config} failed (exit {codes[0]}); see above")
            row = {"jsonl_bytes": _size(log), "lines": log.read_bytes().count(b"\n"), "run_s": round(run_s, 2)}
            if extra:
                row["live_mcap_bytes"] = _size(live)
            for fmt in ("mcap", "rosbag2"):
                target = tmp / f"out.{fmt}"
                export_log(log, target, fmt=fmt, force=True, warn=lambda text: None)  # libraries loaded
                times = [_timed_cpu(lambda: export_log(log, target, fmt=fmt, force=True, warn=lambda text: None))
                         for _ in range(repeat)]
                row[f"{fmt}_export_s"] = round(statistics.median(t[0] for t in times), 3)
                row[f"{fmt}_export_cpu_s"] = round(statistics.median(t[1] for t in times), 3)
                row[f"{fmt}_bytes"] = _size(target)
                row[f"{fmt}_vs_jsonl"] = round(_size(target) / row["jsonl_bytes"], 2)
                if fmt == "mcap":
                    row["mcap_uncompressed_bytes_by_topic"] = _topic_bytes(target)
            out["logs"][name] = row
        # the run without any recording, for the live recorder's cost
        out["run_without_log_s"] = round(_timed(lambda: main(["run", str(config), "--quiet"])), 2)
    return out


def main_(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=120, help="task steps (120 x 30 s = 1 hour of the model)")
    parser.add_argument("--repeat", type=int, default=3, help="timed exports of each format (median)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()):  # the runs' metrics
        result = measure(args.steps, args.repeat)
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"{result['steps']} steps ({result['model_hours']:.2f} h of the model), median of {result['repeat']} exports")
    for name, row in result["logs"].items():
        print(f"\n{name}: JSONL {row['jsonl_bytes'] / 1e6:.2f} MB ({row['lines']} lines), run {row['run_s']} s")
        for fmt in ("mcap", "rosbag2"):
            print(f"  {fmt:<8} export {row[f'{fmt}_export_s']:.2f} s ({row[f'{fmt}_export_cpu_s']:.2f} s CPU), "
                  f"{row[f'{fmt}_bytes'] / 1e6:.2f} MB "
                  f"({row[f'{fmt}_vs_jsonl']:.2f} x the JSONL)")
        by_topic = row["mcap_uncompressed_bytes_by_topic"]
        total = sum(by_topic.values())
        print("  MCAP messages before compression: " + ", ".join(
            f"{topic} {size / total:.0%}" for topic, size in list(by_topic.items())[:4]) + f" of {total / 1e6:.1f} MB")
        if "live_mcap_bytes" in row:
            print(f"  live recording (--mcap) {row['live_mcap_bytes'] / 1e6:.2f} MB")
    print(f"\nrun without --log: {result['run_without_log_s']} s")
    return 0


if __name__ == "__main__":
    sys.exit(main_())
