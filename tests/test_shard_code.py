"""A shard is named by the code that computes it: an edit to a rollout's code (core or plugin)
changes every shard's name, so a resumed command never reuses results of other code."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import empc_core
from empc_core.shards import code as shard_code
from empc_core.shards import run as shard_run
from empc_core.shards.code import code_digest, package_dirs, rollout_code_digest
from empc_core.shards.units import Condition, cut_shards

ROOT = Path(__file__).resolve().parents[1]


def test_the_digest_changes_with_every_edit_to_a_code_file_and_with_nothing_else(tmp_path):
    pkg = tmp_path / "pkg"
    shutil.copytree(Path(empc_core.__file__).parent / "models", pkg)
    before = code_digest([pkg])
    assert code_digest([pkg]) == before  # the same files, the same digest
    engagement = pkg / "engagement.py"
    text = engagement.read_text()
    engagement.write_text(text.replace("return", "return ", 1))  # one byte more in a rollout's model
    edited = code_digest([pkg])
    assert edited != before
    engagement.write_text(text)
    assert code_digest([pkg]) == before
    (pkg / "extra.yaml").write_text("lambda_g: 0.5\n")  # data a rollout may read
    assert code_digest([pkg]) != before
    (pkg / "extra.yaml").unlink()
    (pkg / "workload.py").rename(pkg / "workload2.py")  # the same bytes under another name
    assert code_digest([pkg]) != before
    (pkg / "workload2.py").rename(pkg / "workload.py")
    (pkg / "__pycache__").mkdir(exist_ok=True)
    (pkg / "__pycache__" / "engagement.cpython-311.pyc").write_bytes(b"compiled")
    (pkg / "notes.txt").write_text("not code")
    assert code_digest([pkg]) == before


def test_the_shard_names_carry_the_code_digest_and_a_resumed_command_starts_afresh(tmp_path, monkeypatch):
    run = {"domain": {"name": "feeding"}}
    conditions = [Condition(run, 3, "c")]
    versions = shard_run.shard_versions()
    assert versions["code"] == rollout_code_digest() and len(versions["code"]) == 64
    names = [s.name for s in cut_shards(conditions, 8, versions)]
    edited = [s.name for s in cut_shards(conditions, 8, {**versions, "code": "0" * 64})]
    assert names != edited

    from empc_core.shards.store import ShardStore

    shards = cut_shards(conditions, 8, versions)
    store = ShardStore(tmp_path, "sweep", shards, "empc sweep x.yaml")
    assert store.open() == ""
    store.save(shards[0], [np.zeros((3, 3))])
    moved = cut_shards(conditions, 8, {**versions, "code": "0" * 64})  # the same command after an edit
    note = ShardStore(tmp_path, "sweep", moved, "empc sweep x.yaml").open()
    assert "the shards there are of another configuration" in note and "starting afresh" in note
    assert not (tmp_path / ".shards" / f"{shards[0].name}.json").exists()


@pytest.mark.subprocess
def test_every_module_a_rollout_runs_is_in_the_digest(tmp_path):
    """Run rollouts of every shipped domain in a fresh interpreter and list the modules it
    loaded from this checkout: each lies in a folder the digest reads."""
    script = tmp_path / "probe.py"
    script.write_text(
        "import json, sys\n"
        "from empc_core.config import parse_run_config\n"
        "from empc_core.shards.rollouts import run_shard\n"
        "from empc_core.shards.units import Condition, cut_shards\n"
        "runs = [parse_run_config({'domain': {'name': d}, 'task': {'steps': 3}}, 't').model_dump(mode='json')\n"
        "        for d in ('feeding', 'hair_grooming', 'assembly')]\n"
        "for shard in cut_shards([Condition(r, 2, '') for r in runs], 8, {}):\n"
        "    run_shard(shard)\n"
        "print(json.dumps(sorted({getattr(m, '__file__', None) or '' for m in list(sys.modules.values())})))\n")
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, check=True, cwd=tmp_path)
    loaded = [Path(f).resolve() for f in json.loads(out.stdout.strip().splitlines()[-1]) if f]
    ours = [f for f in loaded if ROOT in f.parents and ".venv" not in f.parts]
    assert any("empc_feeding" in f.parts for f in ours) and any("empc_core" in f.parts for f in ours)
    folders = package_dirs(shard_code.rollout_packages())
    outside = [f for f in ours if not any(folder in f.parents for folder in folders)]
    assert outside == []
    assert shard_code.CODE_SUFFIXES[0] == ".py"
