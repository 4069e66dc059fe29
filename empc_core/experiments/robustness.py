"""``empc robustness``: E-MPC when the user's calibration is wrong (``docs/model.md``).

For each calibration factor ``f`` (the true ``λ_g`` and ``K(q)`` are the calibrated ones times
``f``, ``K`` clipped to [0, 1]) and persona ``g_des``, E-MPC runs with each estimator
(``open_loop``, ``particle``, ``oracle``) for ``sessions`` consecutive sessions of the same user,
the estimator's profile carried from one to the next, and the baselines run one session. Seeds
are shared by every method (rollout ``i``, session ``s``: seed ``i + 10000·(s − 1)``), so the
same true ``g_0`` and the same skill outcomes meet every method. The rollouts run through
:func:`~empc_core.executors.map_ordered` on any executor.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ..config import format_validation_error, parse_run_config, read_yaml
from ..defaults import deep_merge
from ..errors import ConfigError

__all__ = ["RobustnessConfig", "ROBUSTNESS", "Cell", "robustness_cells", "run_cell", "run_cells", "load_robustness_config"]

ROBUSTNESS = Path(__file__).resolve().parent.parent / "defaults" / "robustness.yaml"

_SESSION_SEED = 10000


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Targets(_Strict):
    oracle_share: float = Field(gt=0, le=1)
    alpha: float = Field(gt=0, lt=1)
    no_harm: float = Field(ge=0)
    coverage: tuple[float, float]


class RobustnessConfig(_Strict):
    """The packaged ``empc_core/defaults/robustness.yaml`` (or ``--config FILE``)."""

    base: dict[str, Any]
    factors: list[float] = Field(min_length=1)
    g_des: list[float] = Field(min_length=1)
    rollouts: int = Field(ge=1)
    sessions: int = Field(ge=1, le=100)
    estimators: list[str] = Field(min_length=1)
    estimator_options: dict[str, dict[str, Any]] = Field(
        default_factory=dict, description="options per estimator name (the cell's estimator section is replaced)")
    baselines: dict[str, str] = Field(default_factory=dict)
    interval: float = Field(gt=0, lt=1)
    targets: Targets


def load_robustness_config(path: str | Path | None = None) -> RobustnessConfig:
    """Read and validate the robustness config; errors name the file, the key and the value."""
    p = Path(path) if path is not None else ROBUSTNESS
    try:
        cfg = RobustnessConfig.model_validate(read_yaml(p))
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, str(p), model=RobustnessConfig)) from None
    for f in cfg.factors:
        if not f > 0:
            raise ConfigError(f"{p}: factors: every factor must be > 0 (got {f})")
    parse_run_config(cfg.base, f"{p}: base")  # fail before any work, naming the file
    return cfg


@dataclass(frozen=True)
class Cell:
    """One cell of the grid: the method's label, its estimator (``None`` for a baseline), the
    factor ``f``, the persona ``g_des``, the run config and the rollouts' seeds and sessions."""

    method: str
    estimator: str | None
    factor: float
    g_des: float
    run: dict[str, Any]
    seeds: tuple[int, ...]
    sessions: int


def robustness_cells(cfg: RobustnessConfig, rollouts: int, chunk: int = 10) -> list[Cell]:
    """Every cell, split into chunks of at most ``chunk`` rollouts (the executor's items)."""
    cells = []
    methods = [(f"EMPC[{e}]", "empc", e) for e in cfg.estimators] + [(n, p, None) for n, p in cfg.baselines.items()]
    for f in cfg.factors:
        for g in cfg.g_des:
            for label, policy, est in methods:
                run = deep_merge(copy.deepcopy(cfg.base), {
                    "policy": {"name": policy}, "user": {"g_des": g},
                    "responder": {"options": {"true_user": {"lambda_g_factor": f, "impact_factor": f}}}})
                name = est or "open_loop"
                run["estimator"] = {"name": name, "options": copy.deepcopy(cfg.estimator_options.get(name, {}))}
                for start in range(0, rollouts, chunk):
                    seeds = tuple(range(start, min(rollouts, start + chunk)))
                    cells.append(Cell(label, est, f, g, run, seeds, cfg.sessions if est is not None else 1))
    return cells


def run_cell(cell: Cell) -> list[dict[str, Any]]:
    """The cell's rollouts: per rollout and session, the four metrics and per step the true
    ``g_t``, the estimate and its 90 % interval (module-level, for every executor)."""
    from ..runner import build_session

    session = build_session(parse_run_config(cell.run, "robustness"), "robustness")
    rows = []
    for i in cell.seeds:
        session.user_profile = None
        for s in range(1, cell.sessions + 1):
            result = session.run(seed=i + _SESSION_SEED * (s - 1))
            truth = np.array([r.engagement for r in result.steps])
            if result.estimates:
                mean = np.array([e.mean for e in result.estimates])
                lo = np.array([e.lo for e in result.estimates])
                hi = np.array([e.hi for e in result.estimates])
            else:
                mean = lo = hi = np.full(truth.shape, np.nan)
            rows.append({"rollout": i, "session": s, **result.metrics.as_dict(),
                         "truth": truth, "estimate": mean, "lo": lo, "hi": hi})
            session.user_profile = result.profile
    return rows


def run_cells(cells: list[Cell], executor: str = "process", workers: int = 1, scheduler: str | None = None,
              progress: bool = True) -> list[list[dict[str, Any]]]:
    """:func:`run_cell` of every cell, in order, on ``executor``."""
    from ..executors import map_ordered

    return map_ordered(run_cell, cells, executor, workers=workers, scheduler=scheduler,
                       progress="robustness" if progress else None,
                       weights=[len(c.seeds) * c.sessions for c in cells])
