"""Reading a sweep file: its schema, its base run config, its key paths, then every point's run
config, each validated (and built once) before any rollout runs."""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from ..config import format_validation_error, parse_run_config, read_yaml
from ..errors import ConfigError
from .keys import check_key_path, set_key_path
from .points import sweep_points
from .schema import SweepFile

__all__ = ["Sweep", "load_sweep", "describe_point"]


@dataclass(frozen=True)
class Sweep:
    """A validated sweep.

    Attributes:
        path: the sweep file.
        spec: its contents.
        keys: the swept key paths, in the file's order.
        points: ``{key path: value}`` per point.
        runs: each point's run config, merged over the defaults and validated (JSON-able).
    """

    path: Path
    spec: SweepFile
    keys: tuple[str, ...]
    points: tuple[dict[str, Any], ...]
    runs: tuple[dict[str, Any], ...]


def describe_point(point: dict[str, Any]) -> str:
    """``user.g_des=0.5, policy.name=empc``."""
    return ", ".join(f"{k}={v!r}" if isinstance(v, str) else f"{k}={v}" for k, v in point.items())


def _clean(text: str) -> str:
    """A validation path names a distribution once (``.log_uniform``, not ``.log_uniform.log_uniform``)."""
    for kind in ("uniform", "log_uniform", "int_uniform", "choice"):
        text = text.replace(f".{kind}.{kind}:", f".{kind}:").replace(f".{kind}.n:", ".n:")
    return text.replace(".values.", ".").replace(".values:", ":")


def load_sweep(path: str | Path, validate_components: bool = True) -> Sweep:
    """Read and check ``path``; every problem is a :class:`ConfigError` naming the file, the key
    path, the value and what is allowed. ``validate_components`` also builds each point's
    domain, policy and responder once, so that their options are checked before any work."""
    from ..runner import check_components

    path = Path(path)
    try:
        spec = SweepFile.model_validate(read_yaml(path))
    except ValidationError as exc:
        raise ConfigError(_clean(format_validation_error(exc, str(path), model=SweepFile))) from None
    for key in spec.sweep:
        problem = check_key_path(key)
        if problem:
            raise ConfigError(f"{path}: sweep.{key}: {problem}")
    if isinstance(spec.base, str):
        base_path = (path.parent / spec.base) if not Path(spec.base).is_absolute() else Path(spec.base)
        base, source = read_yaml(base_path), str(base_path)
    else:
        base, source = spec.base, f"{path}: base"
    parse_run_config(base, source)
    points = sweep_points(spec)
    runs = []
    built: set[str] = set()
    for i, point in enumerate(points):
        run = copy.deepcopy(base)
        for key, value in point.items():
            set_key_path(run, key, copy.deepcopy(value))
        where = f"{path}: sweep point {i} ({describe_point(point)})"
        cfg = parse_run_config(run, where)
        resolved = cfg.model_dump(mode="json")
        if validate_components:  # (each distinct set of components is built once)
            check_components(cfg, where, built)
        runs.append(resolved)
    return Sweep(path, spec, tuple(spec.sweep), tuple(points), tuple(runs))
