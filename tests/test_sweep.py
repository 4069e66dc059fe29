"""`empc sweep`: the points of a grid and of a random sample, the tidy and aggregate CSVs,
validation naming the file, key path and value, byte-identical outputs on every executor, a
killed sweep resumed to exactly the uninterrupted output running only the missing shards, and a
worker that raises named with its shard while the finished shards are kept."""

from __future__ import annotations

import csv
import hashlib
import json
import logging
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy import stats

from empc_core.cli import main
from empc_core.errors import ConfigError
from empc_core.plugins import get_registry
from empc_core.shards import RUN_FILE, SHARDS_DIR
from empc_core.sweep import allowed_key_paths, load_sweep

ROOT = Path(__file__).resolve().parents[1]
MEAL = str(ROOT / "configs" / "meal_prep.yaml")


def write_sweep(folder: Path, name: str = "sweep.yaml", **spec) -> Path:
    data = {"base": MEAL, "rollouts": 3, "sweep": {"user.g_des": [0.2, 0.8], "policy.name": ["empc", "random"]}}
    data.update(spec)
    path = folder / name
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def read(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def digests(folder: Path) -> dict[str, str]:
    return {name: hashlib.sha256((folder / name).read_bytes()).hexdigest() for name in ("sweep.csv", "sweep_summary.csv")}


def shard_files(out: Path) -> dict[str, tuple[int, int]]:
    """Shard file -> (inode, mtime in ns): a rewritten file has a new inode."""
    return {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in (out / SHARDS_DIR).glob("*.json")
            if p.name != RUN_FILE}


# ---------------------------------------------------------------- points and validation


def test_a_grid_is_every_combination_in_the_files_order(tmp_path):
    sweep = load_sweep(write_sweep(tmp_path, sweep={
        "user.g_des": [0.2, 0.8], "policy.name": ["empc", "random"],
        "engagement.lambda_g": {"log_uniform": ["1/240", "1/15"], "n": 3}}))
    assert len(sweep.points) == 2 * 2 * 3
    assert [p["user.g_des"] for p in sweep.points[:6]] == [0.2] * 6
    assert [p["policy.name"] for p in sweep.points[:6]] == ["empc"] * 3 + ["random"] * 3
    lams = [p["engagement.lambda_g"] for p in sweep.points[:3]]
    assert all(1 / 240 <= v < 1 / 15 for v in lams) and len(set(lams)) == 3
    assert [p["engagement.lambda_g"] for p in sweep.points[3:6]] == lams  # the same draws on every row
    assert sweep.runs[0]["user"]["g_des"] == 0.2 and sweep.runs[0]["engagement"]["lambda_g"] == lams[0]
    assert sweep.runs[0]["domain"]["options"]["name"] == "meal_prep"  # the base run config underneath


def test_a_sample_draws_each_key_per_point_from_the_seed_alone(tmp_path):
    spec = {"mode": "sample", "points": 20, "seed": 7,
            "sweep": {"user.g_des": {"uniform": [0.1, 0.9]}, "task.steps": {"int_uniform": [3, 5]},
                      "policy.name": ["empc", "random"]}}
    first = load_sweep(write_sweep(tmp_path, "a.yaml", **spec)).points
    spec["sweep"] = dict(reversed(list(spec["sweep"].items())))  # the order of the keys does not matter
    again = load_sweep(write_sweep(tmp_path, "b.yaml", **spec)).points
    assert [dict(sorted(p.items())) for p in first] == [dict(sorted(p.items())) for p in again]
    assert len(first) == 20 and all(0.1 <= p["user.g_des"] < 0.9 and p["task.steps"] in (3, 4, 5) for p in first)
    assert {p["policy.name"] for p in first} == {"empc", "random"}
    spec["seed"] = 8
    assert load_sweep(write_sweep(tmp_path, "c.yaml", **spec)).points != again


@pytest.mark.parametrize("spec, message", [
    ({"sweep": {"user.gdes": [0.2]}}, "sweep.user.gdes: unknown key path 'user.gdes'; allowed key paths: domain.name, "),
    ({"sweep": {"seed": [1, 2]}}, "sweep.seed: 'seed' is not swept"),
    ({"sweep": {"user.g_des": [0.2, 1.5]}}, "sweep point 1 (user.g_des=1.5): user.g_des: Input should be less than "
                                            "or equal to 1 (got 1.5)"),
    ({"sweep": {"policy.name": ["empc", "psychic"]}}, "sweep point 1 (policy.name='psychic'): policy.name: unknown "
                                                      "policy 'psychic'; registered policies: "),
    ({"sweep": {"engagement.lambda_g": {"log_uniform": [0, 1]}, "user.g_des": [0.5]}},
     "sweep.engagement.lambda_g.log_uniform: log_uniform bounds must be > 0"),
    ({"sweep": {"engagement.lambda_g": {"log_uniform": [0.1, 1]}}},
     "sweep.engagement.lambda_g: a distribution in mode grid needs n, the values to draw"),
    ({"sweep": {"user.g_des": {"normal": [0, 1]}}}, "user.g_des: give a list of values or one distribution, one of "
                                                    "choice, int_uniform, log_uniform, uniform"),
    ({"mode": "sample", "sweep": {"user.g_des": [0.2]}}, "mode sample needs points"),
    ({"rollouts": 0}, "rollouts: Input should be greater than or equal to 1 (got 0)"),
    ({"colour": "red"}, "colour: unknown key 'colour'; allowed keys: base, mode, points, rollouts, seed, sweep"),
    ({"base": "missing.yaml"}, "missing.yaml: cannot read"),
])
def test_a_bad_sweep_file_is_refused_naming_the_file_key_and_value(tmp_path, capsys, spec, message):
    path = write_sweep(tmp_path, **spec)
    with pytest.raises(ConfigError) as err:
        load_sweep(path)
    assert str(err.value).startswith(str(path) if "missing" not in message else str(tmp_path)), str(err.value)
    assert message in str(err.value)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    assert message in capsys.readouterr().err


def test_the_allowed_key_paths_cover_the_run_config():
    allowed = allowed_key_paths()
    assert {"user.g_des", "user.tau_w", "engagement.lambda_g", "policy.name", "policy.options.*",
            "domain.options.*", "task.steps", "workload.weights"} <= set(allowed)
    assert "seed" not in allowed


# ---------------------------------------------------------------- outputs


def test_the_tidy_and_aggregate_csvs(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sweep", str(write_sweep(tmp_path)), "--out", str(out), "--executor", "serial", "--no-progress"]) == 0
    assert f"wrote {out}/sweep.csv (12 rollouts), {out}/sweep_summary.csv (4 points)" in capsys.readouterr().out
    tidy = read(out / "sweep.csv")
    assert list(tidy[0]) == ["point", "user.g_des", "policy.name", "rollout", "skill_success", "engagement_acc",
                             "workload_compliance", "satisfaction", "steps", "attempts", "queries", "steps_succeeded"]
    assert len(tidy) == 12 and [r["rollout"] for r in tidy[:3]] == ["0", "1", "2"]
    assert {(r["user.g_des"], r["policy.name"]) for r in tidy} == {("0.2", "empc"), ("0.2", "random"),
                                                                  ("0.8", "empc"), ("0.8", "random")}
    assert all(r["steps"] == "10" and int(r["steps_succeeded"]) <= 10 <= int(r["attempts"]) for r in tidy)
    summary = read(out / "sweep_summary.csv")
    assert len(summary) == 4
    for row in summary:
        sat = np.array([float(r["satisfaction"]) for r in tidy if r["point"] == row["point"]])
        assert float(row["satisfaction_mean"]) == pytest.approx(sat.mean(), abs=1e-6)
        assert float(row["satisfaction_sd"]) == pytest.approx(sat.std(ddof=1), abs=1e-6)
        half = stats.t.ppf(0.975, 2) * sat.std(ddof=1) / np.sqrt(3)
        assert float(row["satisfaction_ci95_low"]) == pytest.approx(sat.mean() - half, abs=2e-6)
        assert float(row["satisfaction_ci95_high"]) == pytest.approx(sat.mean() + half, abs=2e-6)
        assert row["rollouts"] == "3"
    manifest = json.loads((out / "MANIFEST.json").read_text(encoding="utf-8"))
    assert manifest["complete"] and sorted(manifest["files"]) == ["sweep.csv", "sweep_summary.csv"]


@pytest.mark.subprocess
def test_a_sweep_writes_the_same_bytes_on_every_executor(tmp_path, cluster):
    path = write_sweep(tmp_path, sweep={"user.g_des": [0.2, 0.8], "policy.name": ["empc", "random"],
                                        "engagement.lambda_g": {"log_uniform": ["1/240", "1/15"], "n": 2}})
    runs = {"serial": ["--executor", "serial"], "process1": ["--executor", "process"],
            "process2": ["--executor", "process", "--workers", "2", "--shard-size", "2"],  # points split in two
            "dask2": ["--executor", "dask", "--scheduler", cluster, "--shard-size", "5"]}
    found = {}
    for name, options in runs.items():
        assert main(["sweep", str(path), "--out", str(tmp_path / name), "--no-progress", *options]) == 0
        found[name] = digests(tmp_path / name)
    for name, value in found.items():
        assert value == found["serial"], name


@pytest.mark.subprocess
def test_dask_starts_a_local_cluster_of_its_own(tmp_path):
    pytest.importorskip("distributed")
    path = write_sweep(tmp_path, rollouts=2)
    assert main(["sweep", str(path), "--out", str(tmp_path / "serial"), "--executor", "serial", "--no-progress"]) == 0
    assert main(["sweep", str(path), "--out", str(tmp_path / "dask"), "--executor", "dask", "--workers", "2",
                 "--no-progress"]) == 0
    assert digests(tmp_path / "dask") == digests(tmp_path / "serial")


# ---------------------------------------------------------------- resuming


def counting_shards(monkeypatch, stop_after: int | None = None) -> list[str]:
    """Record the shards run (serial executor, this process); raise KeyboardInterrupt, as a
    Ctrl-C would, when ``stop_after`` shards are done."""
    import empc_core.shards.run as run_module
    from empc_core.shards.rollouts import run_shard as real
    ran: list[str] = []

    def counting(shard):
        if stop_after is not None and len(ran) == stop_after:
            raise KeyboardInterrupt
        ran.append(shard.name)
        return real(shard)

    monkeypatch.setattr(run_module, "run_shard", counting)
    return ran


def test_an_interrupted_sweep_resumes_running_only_the_missing_shards(tmp_path, monkeypatch, capsys):
    path = write_sweep(tmp_path)
    args = ["sweep", str(path), "--executor", "serial", "--shard-size", "2", "--no-progress"]
    assert main([*args, "--out", str(tmp_path / "whole")]) == 0  # 4 points × 3 rollouts: 8 shards
    out = tmp_path / "cut"
    ran = counting_shards(monkeypatch, stop_after=3)
    with pytest.raises(KeyboardInterrupt):
        main([*args, "--out", str(out)])
    kept = shard_files(out)
    assert len(kept) == 3 and not (out / "MANIFEST.json").exists()
    capsys.readouterr()
    ran = counting_shards(monkeypatch)
    assert main([*args, "--out", str(out)]) == 0
    assert "resuming: 3 of 8 shards (5 rollouts) are done; running the other 5" in capsys.readouterr().err
    assert len(ran) == 5 and not set(ran) & {name.removesuffix(".json") for name in kept}
    assert {k: v for k, v in shard_files(out).items() if k in kept} == kept  # not rewritten
    assert digests(out) == digests(tmp_path / "whole")
    ran = counting_shards(monkeypatch)
    assert main([*args, "--out", str(out)]) == 0 and ran == []  # all done: nothing runs
    assert "all 8 shards (12 rollouts) are done already" in capsys.readouterr().err


def test_a_changed_sweep_starts_afresh_and_says_so(tmp_path, capsys):
    path = write_sweep(tmp_path)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--executor", "serial", "--no-progress"]) == 0
    old = shard_files(out)
    write_sweep(tmp_path, sweep={"user.g_des": [0.2, 0.5], "policy.name": ["empc", "random"]})
    capsys.readouterr()
    assert main(["sweep", str(path), "--out", str(out), "--executor", "serial", "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert f"{out / SHARDS_DIR}: the shards there are of another configuration (`empc sweep {path} --rollouts 3`" in err
    assert "starting afresh" in err and not set(shard_files(out)) & set(old)
    assert {r["user.g_des"] for r in read(out / "sweep.csv")} == {"0.2", "0.5"}
    assert main(["sweep", str(path), "--out", str(out), "--executor", "serial", "--no-progress", "--fresh"]) == 0
    assert "starting afresh (--fresh)" in capsys.readouterr().err


@pytest.mark.timeout(600)
@pytest.mark.subprocess
def test_a_killed_sweep_resumed_gives_exactly_the_uninterrupted_output(tmp_path, capsys):
    # 12 points of 2 rollouts with 200 steps each, a shard per point: the kill lands once 3
    # shards are written, with most of the sweep still to run (each shard takes a good part of
    # a second), so the resume has both kept and missing shards to deal with, as with any size.
    spec = {"rollouts": 2, "base": {**yaml.safe_load(Path(MEAL).read_text(encoding="utf-8")), "task": {"steps": 200}},
            "sweep": {"user.g_des": [round(0.1 + 0.15 * i, 2) for i in range(6)], "policy.name": ["empc", "random"]}}
    path = write_sweep(tmp_path, **spec)
    out = tmp_path / "killed"
    args = ["sweep", str(path), "--shard-size", "2", "--no-progress"]
    proc = subprocess.Popen([sys.executable, "-m", "empc_core.cli", *args, "--out", str(out)], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 120
    while proc.poll() is None and time.monotonic() < deadline and (
            not (out / SHARDS_DIR).is_dir() or len(shard_files(out)) < 3):
        time.sleep(0.005)
    assert proc.poll() is None, "the sweep ended before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)  # the command and its worker process
    proc.wait(30)
    kept = shard_files(out)
    assert 3 <= len(kept) < 12 and not (out / "MANIFEST.json").exists()
    capsys.readouterr()
    assert main([*args, "--out", str(out), "--executor", "serial"]) == 0  # shards do not depend on the executor
    assert f"resuming: {len(kept)} of 12 shards" in capsys.readouterr().err
    assert {k: v for k, v in shard_files(out).items() if k in kept} == kept
    assert main([*args, "--out", str(tmp_path / "whole"), "--executor", "process", "--workers", "2"]) == 0
    assert digests(out) == digests(tmp_path / "whole")


# ---------------------------------------------------------------- a worker that raises


class Exploding:
    """A policy that never asks, and raises at the decision of its ``at`` step (if the task has it)."""

    name = "exploding"

    def __init__(self, options):
        self.at = options.get("at")

    def reset(self, seed=None):
        pass

    def decide(self, state):
        from empc_core.control.policy import Decision

        if state.t == self.at:
            raise RuntimeError(f"the policy broke at step {state.t}")
        return Decision(None)


@pytest.fixture
def exploding():
    reg = get_registry()
    reg.add("policy", "exploding", Exploding, "acme-policies")
    yield
    reg._entries["policy"].pop("exploding")


@pytest.fixture(scope="module")
def threaded_cluster():
    """Dask workers as threads of this process, which see the policy registered here."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,  # in-process transport
                                  dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR) as local:
        yield local.scheduler_address


@pytest.mark.parametrize("executor", ["serial", pytest.param("dask", marks=pytest.mark.slow)])
def test_a_worker_raising_names_the_shard_and_the_error_and_keeps_the_finished_shards(
        tmp_path, capsys, exploding, executor, request):
    path = write_sweep(tmp_path, base={**yaml.safe_load(Path(MEAL).read_text(encoding="utf-8")),
                                       "policy": {"name": "exploding"}},
                       sweep={"policy.options.at": [11, 12, 13, 14, 5], "user.g_des": [0.2, 0.8]})  # T = 10
    options = (["--executor", "serial"] if executor == "serial"
               else ["--executor", "dask", "--scheduler", request.getfixturevalue("threaded_cluster")])
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--shard-size", "3", "--no-progress", *options]) == 1
    err = capsys.readouterr().err
    # points 8 and 9 (at = 5) are shards 8 and 9, one shard per point of 3 rollouts; in parallel either fails first
    assert re.search(r"error: shard (8|9) \(\w{12}\): rollouts 0-2 of point \1 \(policy.options.at=5, user.g_des=0\.[28]\) "
                     r"failed: RuntimeError: the policy broke at step 5 \(at \S+test_sweep.py:\d+\); the \d+ finished "
                     r"shards are kept in ", err), err
    assert f"shards are kept in {out / SHARDS_DIR}: run the same command again to finish the rest" in err
    if executor == "serial":
        assert "error: shard 8 " in err
    kept = shard_files(out)
    assert len(kept) >= (8 if executor == "serial" else 1) and not (out / "MANIFEST.json").exists()
    assert not (out / "sweep.csv").exists()


@pytest.mark.slow
def test_the_shipped_example_is_a_valid_sweep():
    sweep = load_sweep(ROOT / "configs" / "sweep_feeding.yaml")
    assert len(sweep.points) == 30 and sweep.keys == ("user.g_des", "policy.name", "engagement.lambda_g")
    assert all(run["domain"]["name"] == "feeding" for run in sweep.runs)
