"""A registered component built from a section of a run config, its errors placed in that file.

Below the runner, the commands that build one component of a run (``empc plan``'s policy,
``empc preflight``'s driver and domain, a shard's policy) and the runner itself build it here.
"""

from __future__ import annotations

from typing import Any

from pydantic import ValidationError

from .config import format_validation_error
from .defaults import DefaultedOptions, deep_merge, load_defaults
from .errors import ConfigError, RegistryError
from .plugins import Registry

__all__ = ["build_component"]


def build_component(registry: Registry, kind: str, section: str, name: str, options: dict[str, Any],
                    source: str, *args: Any) -> Any:
    """Create a registered component, placing any error at ``source: section.options``."""
    try:
        entry = registry.get(kind, name)
    except RegistryError as exc:
        raise ConfigError(f"{source}: {section}.name: {exc}") from None
    if kind == "policy":
        options = deep_merge(load_defaults("policies.yaml").get(name, {}), options)
    try:
        return registry.create(kind, name, options, *args)
    except ValidationError as exc:
        model = entry.options_model
        packaged = isinstance(model, type) and issubclass(model, DefaultedOptions)
        if packaged and all(err["type"] != "missing" and not _given(options, err["loc"]) for err in exc.errors()):
            # every refused value came from the plugin's packaged defaults, none from the user
            source = f"plugin {entry.plugin!r} (its packaged defaults, not your config: tell the plugin's authors)"
        raise ConfigError(format_validation_error(exc, source, f"{section}.options.", entry.options_model)) from None


def _given(options: Any, loc: tuple) -> bool:
    """Whether the key path ``loc`` of a validation error is in the user's ``options``."""
    node = options
    for part in loc:
        if isinstance(node, dict) and part in node:
            node = node[part]
        elif isinstance(node, list) and isinstance(part, int) and part < len(node):
            node = node[part]
        else:
            return False
    return True
