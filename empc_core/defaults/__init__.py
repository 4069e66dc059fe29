"""The packaged default YAML files: the paper's numbers live here, not in code."""

from __future__ import annotations

import copy
from functools import lru_cache
from importlib.resources import files
from typing import Any

import yaml
from pydantic import BaseModel, ConfigDict, model_validator

from ..compat import has_old_keys, rename_old_keys
from ..errors import ConfigError

__all__ = ["load_defaults", "deep_merge", "package_yaml", "fresh_copy", "DefaultedOptions"]


@lru_cache(maxsize=None)
def _parsed(name: str) -> dict[str, Any]:
    return yaml.safe_load(files(__package__).joinpath(name).read_text(encoding="utf-8")) or {}


def fresh_copy(value: Any) -> Any:
    """A deep copy of parsed YAML: its dicts and lists anew, its strings, numbers, booleans and
    nulls shared (immutable); anything else through ``copy.deepcopy``. Five times cheaper than
    ``copy.deepcopy`` on the packaged files, which every run config and component copies."""
    if type(value) is dict:
        return {k: fresh_copy(v) for k, v in value.items()}
    if type(value) is list:
        return [fresh_copy(v) for v in value]
    if value is None or type(value) in (str, int, float, bool):
        return value
    return copy.deepcopy(value)


def load_defaults(name: str) -> dict[str, Any]:
    """A fresh copy of the packaged defaults file ``name`` (e.g. ``"run.yaml"``)."""
    return fresh_copy(_parsed(name))


def deep_merge(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    """``override`` merged over ``base``, key by key for nested dicts; other values replace."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = value
    return out


@lru_cache(maxsize=None)
def _parsed_package(package: str, name: str) -> dict[str, Any]:
    where = f"{package}/{name} (a file the plugin ships, not your config: tell the plugin's authors)"
    try:
        data = yaml.safe_load(files(package).joinpath(name).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{where}: cannot read: {exc}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{where}: invalid YAML: {exc}") from None
    if data is not None and not isinstance(data, dict):
        raise ConfigError(f"{where}: the top level must be a mapping of keys, got {type(data).__name__}")
    return data or {}


def package_yaml(package: str, name: str = "defaults.yaml") -> dict[str, Any]:
    """A fresh copy of the YAML file ``name`` shipped inside ``package`` (parsed once)."""
    return fresh_copy(_parsed_package(package, name))


@lru_cache(maxsize=None)
def _packaged_old_keys(cls: type) -> bool:
    return has_old_keys(cls.defaults())


class DefaultedOptions(BaseModel):
    """Base of a plugin's options model whose defaults are a YAML file of its package: the
    user's options are merged over :meth:`defaults` before validation, so every number lives in
    that file and unknown keys are still refused."""

    model_config = ConfigDict(extra="forbid")

    @classmethod
    def defaults(cls) -> dict[str, Any]:
        """A fresh dict of the defaults (override; e.g. ``package_yaml(__package__)``)."""
        return {}

    @model_validator(mode="before")
    @classmethod
    def _merge_defaults(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        # a former key (answer_kind) on either side is read as its new name before the merge, so
        # that the user's value replaces the packaged one whichever name each of them uses (the
        # packaged file is searched for one once per class)
        packaged = cls.defaults()
        if _packaged_old_keys(cls):
            packaged = rename_old_keys(packaged)
        return deep_merge(packaged, rename_old_keys(data))
