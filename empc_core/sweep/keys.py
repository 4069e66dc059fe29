"""Which keys of a run config a sweep may vary: every field of :class:`~empc_core.config.RunConfig`
by its dotted path, and anything under a component's ``options`` (validated by the component)."""

from __future__ import annotations

import typing
from typing import Any

from pydantic import BaseModel

from ..config import RunConfig

__all__ = ["allowed_key_paths", "check_key_path", "set_key_path", "NOT_SWEPT"]

#: Keys a sweep does not vary, and why.
NOT_SWEPT = {"seed": "the rollouts' seeds are 0 .. rollouts - 1 at every point (common random numbers)"}


def _model_of(annotation: Any) -> type[BaseModel] | None:
    for candidate in (annotation, *typing.get_args(annotation)):
        if isinstance(candidate, type) and issubclass(candidate, BaseModel):
            return candidate
    return None


def _is_mapping(annotation: Any) -> bool:
    return typing.get_origin(annotation) is dict or annotation is dict


def allowed_key_paths(model: type[BaseModel] = RunConfig, prefix: str = "") -> list[str]:
    """Every key path a sweep may set, sorted; ``X.*`` means any key under ``X`` (a component's
    options, the impacts by query type)."""
    out: list[str] = []
    for name, field in model.model_fields.items():
        path = prefix + name
        if path in NOT_SWEPT:
            continue
        inner = _model_of(field.annotation)
        if inner is not None and typing.get_origin(field.annotation) is not list:
            out += allowed_key_paths(inner, path + ".")
        elif _is_mapping(field.annotation):
            out += [path, path + ".*"]
        else:
            out.append(path)
    return sorted(out)


def check_key_path(path: str) -> str | None:
    """``None`` when a sweep may set ``path``, else why not (listing what is allowed)."""
    if path in NOT_SWEPT:
        return f"{path!r} is not swept: {NOT_SWEPT[path]}"
    allowed = allowed_key_paths()
    if path in allowed or any(path.startswith(a[:-1]) and len(path) > len(a) - 1 for a in allowed if a.endswith(".*")):
        return None
    return f"unknown key path {path!r}; allowed key paths: {', '.join(allowed)}"


def set_key_path(run: dict[str, Any], path: str, value: Any) -> None:
    """Set ``run[a][b][c] = value`` for ``path = "a.b.c"``, creating mappings on the way."""
    node = run
    *parents, last = path.split(".")
    for part in parents:
        child = node.get(part)
        if not isinstance(child, dict):
            child = node[part] = {}
        node = child
    node[last] = value
