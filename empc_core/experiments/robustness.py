"""``empc robustness``: E-MPC when the user's calibration is wrong (``docs/model.md``).

For each calibration factor ``f`` (the true ``λ_g`` and ``K(q)`` are the calibrated ones times
``f``, ``K`` clipped to [0, 1]) and persona ``g_des``, E-MPC runs with each estimator
(``open_loop``, ``particle``, ``true_state``) for ``sessions`` consecutive sessions of the same
user, the estimator's profile carried from one to the next, and the baselines run one session.
The grid runs once per *seed set*: the set starting at ``S`` has the rollouts ``S .. S + n − 1``
(``--seed S``; the config's ``seeds``), and its rollout ``i``, session ``s`` has the seed
``i + 10000·(s − 1)``. Seeds are shared by every method, so the same true ``g_0`` and the same
skill outcomes meet every method (paired comparisons, :mod:`.paired`). The rollouts run through
:func:`~empc_core.executors.map_ordered` on any executor.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from ..compat import removed, removed_message
from ..config import DistinctFloats, format_validation_error, parse_run_config, read_yaml
from ..defaults import deep_merge
from ..errors import ConfigError

__all__ = ["RobustnessConfig", "ROBUSTNESS", "Cell", "robustness_cells", "run_cell", "run_cells", "load_robustness_config",
           "seed_sets", "seed_role", "TRUE_STATE"]

ROBUSTNESS = Path(__file__).resolve().parent.parent / "defaults" / "robustness.yaml"

_SESSION_SEED = 10000

#: The estimator E-MPC plans with when it is given the simulated user's true state.
TRUE_STATE = "true_state"


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Targets(_Strict):
    """What the study asks of the particle filter (``docs/model.md``), each checked per seed set."""

    true_state_share: float = Field(
        gt=0, le=1, description="at the smallest and largest f, particle's Satisfaction >= this share of E-MPC's "
                                "with the true state")
    alpha: float = Field(gt=0, lt=1, description="level of the rank test reported beside each verdict (the "
                                                 "verdicts are the 95 % intervals' alone, .decision)")
    no_harm: float = Field(ge=0, description="non-inferiority margin: at the no_harm_factors, the lower bound of the "
                                             "95 % interval of particle − open_loop above −no_harm × open_loop's "
                                             "mean, in every seed set and pooled")
    no_harm_factors: DistinctFloats = Field(default_factory=lambda: [1.0], min_length=1,
                                         description="the factors f where the no-harm target applies")
    coverage: tuple[float, float] = Field(description="the interval's coverage of the true g over the grid")

    @model_validator(mode="before")
    @classmethod
    def _removed_names(cls, data: Any) -> Any:
        if isinstance(data, dict) and "oracle_share" in data:
            raise ValueError(removed_message("targets.oracle_share", "config key"))
        return data


class RobustnessConfig(_Strict):
    """The packaged ``empc_core/defaults/robustness.yaml`` (or ``--config FILE``)."""

    base: dict[str, Any]
    factors: DistinctFloats = Field(min_length=1)
    g_des: DistinctFloats = Field(min_length=1)
    rollouts: int = Field(ge=1, lt=_SESSION_SEED, description="seeded rollouts per cell and seed set")
    seeds: list[int] = Field(default_factory=lambda: [0], min_length=1,
                             description="the first seed of each seed set (rollouts S .. S + rollouts - 1)")
    design_seeds: list[int] = Field(default_factory=list,
                                    description="first seeds of the sets design choices were made on; a run on "
                                                "them is a design run, its verdicts are no evidence")
    sessions: int = Field(ge=1, le=100)
    estimators: list[str] = Field(min_length=1)
    estimator_options: dict[str, dict[str, Any]] = Field(
        default_factory=dict, description="options per estimator name (the cell's estimator section is replaced)")
    baselines: dict[str, str] = Field(default_factory=dict)
    interval: float = Field(gt=0, lt=1)
    targets: Targets

    @field_validator("estimators")
    @classmethod
    def _removed_names(cls, names: list[str]) -> list[str]:
        for name in names:
            if removed(name, "registered name") is not None:
                raise ValueError(f"estimator {removed_message(name, 'registered name')}")
        return names

    @field_validator("seeds")
    @classmethod
    def _natural(cls, seeds: list[int]) -> list[int]:
        bad = [s for s in seeds if s < 0]
        if bad:
            raise ValueError(f"every first seed must be >= 0 (got {bad[0]})")
        return seeds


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
    missing = [f for f in cfg.targets.no_harm_factors if f not in cfg.factors]
    if missing:
        raise ConfigError(f"{p}: targets.no_harm_factors: {missing[0]:g} is not one of the factors "
                          f"({', '.join(f'{f:g}' for f in cfg.factors)})")
    parse_run_config(cfg.base, f"{p}: base")  # fail before any work, naming the file
    seed_sets(cfg.seeds, cfg.rollouts, str(p))
    unused = sorted(set(cfg.estimator_options) - set(cfg.estimators) - {"open_loop"})
    if unused:
        raise ConfigError(f"{p}: estimator_options: {unused[0]!r} is not one of the estimators "
                          f"({', '.join(cfg.estimators)}); its options would be ignored")
    lo, hi = cfg.targets.coverage
    if not 0 <= lo <= hi <= 1:
        raise ConfigError(f"{p}: targets.coverage: must be [lo, hi] with 0 <= lo <= hi <= 1, got [{lo:g}, {hi:g}]")
    from ..runner import check_components

    built: set[str] = set()
    for cell in robustness_cells(cfg, 1, seeds=cfg.seeds[:1]):  # every method's components, built once each
        where = f"{p}: base with {cell.method} at f = {cell.factor:g}, g_des = {cell.g_des:g}"
        check_components(parse_run_config(cell.run, where), where, built)
    return cfg


def seed_sets(starts: list[int], rollouts: int, source: str = "--seed") -> list[tuple[int, ...]]:
    """The rollouts of each seed set, ``(S, S + 1, .., S + rollouts − 1)`` per first seed ``S``.

    Raises:
        ConfigError: a first seed is negative, two sets share a seed, or a set reaches the seeds of
            the second session (``10000``), naming ``source``.
    """
    sets = []
    for s in starts:
        if s < 0:
            raise ConfigError(f"{source}: seeds: every first seed must be >= 0 (got {s})")
        if s + rollouts > _SESSION_SEED:
            raise ConfigError(f"{source}: seeds: the set from {s} with {rollouts} rollouts reaches seed "
                              f"{_SESSION_SEED}, which the second session of rollout 0 uses; start below "
                              f"{_SESSION_SEED - rollouts}")
        sets.append(tuple(range(s, s + rollouts)))
    for i, a in enumerate(sets):
        for b in sets[i + 1:]:
            if set(a) & set(b):
                raise ConfigError(f"{source}: seeds: the sets from {a[0]} and {b[0]} share seeds with {rollouts} "
                                  f"rollouts each; give first seeds at least {rollouts} apart")
    return sets


def seed_role(starts: list[int], rollouts: int, design: list[int]) -> str:
    """``"evaluation"`` when no seed of the sets from ``starts`` is a seed of the design sets
    (``design``: their first seeds, the same ``rollouts``), ``"design"`` when every set is a
    design set, else ``"mixed"``."""
    used = {i for s in design for i in range(s, s + rollouts)}
    hit = [bool(used & set(range(s, s + rollouts))) for s in starts]
    return "evaluation" if not any(hit) else "design" if all(s in design for s in starts) else "mixed"


@dataclass(frozen=True)
class Cell:
    """One cell of the grid in one seed set: the method's label, its estimator (``None`` for a
    baseline), the factor ``f``, the persona ``g_des``, the run config, the first seed of its set
    (``seed_set``) and the rollouts' seeds and sessions."""

    method: str
    estimator: str | None
    factor: float
    g_des: float
    run: dict[str, Any]
    seeds: tuple[int, ...]
    sessions: int
    seed_set: int = 0


def robustness_cells(cfg: RobustnessConfig, rollouts: int, chunk: int = 10,
                     seeds: list[int] | None = None) -> list[Cell]:
    """Every cell of every seed set (``seeds``: first seeds, default the config's), split into
    chunks of at most ``chunk`` rollouts (the executor's items)."""
    cells = []
    methods = [(f"EMPC[{e}]", "empc", e) for e in cfg.estimators] + [(n, p, None) for n, p in cfg.baselines.items()]
    starts = cfg.seeds if seeds is None else seeds
    for first, rollout_seeds in zip(starts, seed_sets(starts, rollouts)):
        for f in cfg.factors:
            for g in cfg.g_des:
                for label, policy, est in methods:
                    run = deep_merge(copy.deepcopy(cfg.base), {
                        "policy": {"name": policy}, "user": {"g_des": g},
                        "responder": {"options": {"true_user": {"lambda_g_factor": f, "impact_factor": f}}}})
                    name = est or "open_loop"
                    run["estimator"] = {"name": name, "options": copy.deepcopy(cfg.estimator_options.get(name, {}))}
                    for start in range(0, rollouts, chunk):
                        cells.append(Cell(label, est, f, g, run, rollout_seeds[start:start + chunk],
                                          cfg.sessions if est is not None else 1, first))
    return cells


def run_cell(cell: Cell) -> list[dict[str, Any]]:
    """The cell's rollouts: per rollout and session, the four metrics, per step the estimate's
    error ``ĝ_t − g_t`` (``error``; NaN without an estimate) and whether its 90 % interval
    covers the true ``g_t`` (``covered``, within 1e-9), and a particle filter's posterior share
    of the calibration at the end (module-level, for every executor). Only what the tables read
    is kept: two arrays per session rather than four."""
    from ..runner import build_session

    session = build_session(parse_run_config(cell.run, "robustness"), "robustness")
    rows = []
    for i in cell.seeds:
        session.estimator_state = None
        if hasattr(session.responder, "person"):
            session.responder.person = i  # one person per rollout, over its sessions and every method
        for s in range(1, cell.sessions + 1):
            result = session.run(seed=i + _SESSION_SEED * (s - 1))
            truth = np.array([r.engagement for r in result.steps])
            if result.estimates:
                mean = np.array([e.mean for e in result.estimates])
                lo = np.array([e.lo for e in result.estimates])
                hi = np.array([e.hi for e in result.estimates])
            else:
                mean = lo = hi = np.full(truth.shape, np.nan)
            rows.append({"seed_set": cell.seed_set, "rollout": i, "session": s, **result.metrics.as_dict(),
                         "error": mean - truth, "covered": (lo - 1e-9 <= truth) & (truth <= hi + 1e-9),
                         "calibration_share": _calibration_share(result.profile)})
            session.estimator_state = result.profile
    return rows


def _calibration_share(profile: dict[str, Any] | None) -> float | None:
    """The posterior weight of the hypothesis that the calibration holds, at the session's end
    (a particle filter's profile: the weights of its calibrated particles), else ``None``."""
    if not profile or "calibrated" not in profile:
        return None
    w = np.asarray(profile["weights"], dtype=float)
    return float(w[np.asarray(profile["calibrated"], dtype=bool)].sum() / w.sum())


def run_cells(cells: list[Cell], executor: str = "process", workers: int = 1, scheduler: str | None = None,
              progress: bool = True) -> list[list[dict[str, Any]]]:
    """:func:`run_cell` of every cell, in order, on ``executor``."""
    from ..executors import map_ordered

    return map_ordered(run_cell, cells, executor, workers=workers, scheduler=scheduler,
                       progress="robustness" if progress else None,
                       weights=[len(c.seeds) * c.sessions for c in cells])
