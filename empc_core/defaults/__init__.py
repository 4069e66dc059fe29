"""The packaged default YAML files: the paper's numbers live here, not in code."""

from __future__ import annotations

import copy
from functools import lru_cache
from importlib.resources import files
from typing import Any

import yaml

__all__ = ["load_defaults", "deep_merge"]


@lru_cache(maxsize=None)
def _parsed(name: str) -> dict[str, Any]:
    return yaml.safe_load(files(__package__).joinpath(name).read_text(encoding="utf-8")) or {}


def load_defaults(name: str) -> dict[str, Any]:
    """A fresh copy of the packaged defaults file ``name`` (e.g. ``"run.yaml"``)."""
    return copy.deepcopy(_parsed(name))


def deep_merge(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    """``override`` merged over ``base``, key by key for nested dicts; other values replace."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = value
    return out
