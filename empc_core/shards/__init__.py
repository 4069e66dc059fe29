"""Shards: a command's rollouts cut into pieces named by what determines them, run on an
executor, kept in ``OUT/.shards/`` so that a killed command resumes where it stopped.

``run_conditions`` is the entry point (``empc reproduce``, ``compare`` and ``sweep`` use it); see
docs/sweeps.md.
"""

from .rollouts import ROLLOUT_COLUMNS, run_shard
from .run import ExecutionSettings, package_versions, run_conditions, shard_versions
from .store import RUN_FILE, SHARDS_DIR, ShardStore
from .units import DEFAULT_SHARD_SIZE, FORMAT, Condition, Shard, Unit, canonical_json, cut_shards

__all__ = ["ROLLOUT_COLUMNS", "run_shard", "ExecutionSettings", "package_versions", "shard_versions", "run_conditions", "RUN_FILE",
           "SHARDS_DIR", "ShardStore", "DEFAULT_SHARD_SIZE", "FORMAT", "Condition", "Shard", "Unit", "canonical_json",
           "cut_shards"]
