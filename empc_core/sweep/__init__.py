"""``empc sweep``: a grid or a random sample over any keys of a run config, seeded rollouts at
every point, a tidy CSV and an aggregate CSV (docs/sweeps.md)."""

from .keys import NOT_SWEPT, allowed_key_paths, check_key_path, set_key_path
from .load import Sweep, describe_point, load_sweep
from .points import draw, sweep_points
from .run import SWEEP_FILES, run_sweep
from .schema import Choice, IntUniform, LogUniform, SweepFile, Uniform
from .tables import COUNT_NAMES, interval, summary_table, tidy_table, value_text

__all__ = ["NOT_SWEPT", "allowed_key_paths", "check_key_path", "set_key_path", "Sweep", "describe_point", "load_sweep",
           "draw", "sweep_points", "SWEEP_FILES", "run_sweep", "Choice", "IntUniform", "LogUniform", "SweepFile",
           "Uniform", "COUNT_NAMES", "interval", "summary_table", "tidy_table", "value_text"]
