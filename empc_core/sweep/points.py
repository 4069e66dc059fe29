"""From a sweep file's ``sweep`` section to its points: every combination (mode grid) or
``points`` random draws (mode sample). Draws depend on the file's ``seed`` and the key path
alone, so a point's values never depend on the order of the keys or on the executor."""

from __future__ import annotations

import hashlib
import itertools
import math
from typing import Any

import numpy as np

from .schema import Choice, IntUniform, LogUniform, SweepFile, Uniform

__all__ = ["sweep_points", "draw"]


def _rng(seed: int, path: str) -> np.random.Generator:
    digest = hashlib.blake2b(f"sweep:{seed}:{path}".encode(), digest_size=16).digest()
    return np.random.Generator(np.random.PCG64(int.from_bytes(digest, "little")))


def draw(spec: Uniform | LogUniform | IntUniform | Choice | list, rng: np.random.Generator, n: int) -> list[Any]:
    """``n`` values of ``spec`` (a list is drawn from like a ``choice``), as plain Python values."""
    if isinstance(spec, list):
        spec = Choice(choice=spec)
    if isinstance(spec, Choice):
        return [spec.choice[i] for i in rng.integers(0, len(spec.choice), size=n)]
    if isinstance(spec, IntUniform):
        low, high = spec.int_uniform
        return [int(v) for v in rng.integers(low, high + 1, size=n)]
    if isinstance(spec, LogUniform):
        low, high = spec.log_uniform
        return [float(math.exp(v)) for v in rng.uniform(math.log(low), math.log(high), size=n)]
    low, high = spec.uniform
    return [float(v) for v in rng.uniform(low, high, size=n)]


def sweep_points(cfg: SweepFile) -> list[dict[str, Any]]:
    """Every point as ``{key path: value}``, keys in the file's order. Mode grid: the product
    of every key's values (a distribution contributes ``n`` draws), the last key varying
    fastest; mode sample: ``points`` points, each key drawn independently."""
    paths = list(cfg.sweep)
    if cfg.mode == "grid":
        axes = [spec if isinstance(spec, list) else draw(spec, _rng(cfg.seed, path), spec.n)
                for path, spec in cfg.sweep.items()]
        return [dict(zip(paths, combo)) for combo in itertools.product(*axes)]
    columns = [draw(cfg.sweep[path], _rng(cfg.seed, path), cfg.points) for path in paths]
    return [dict(zip(paths, values)) for values in zip(*columns)]
