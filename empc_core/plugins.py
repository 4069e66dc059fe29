"""The plugin manager: built-ins first, then the ``empc`` entry points, each checked.

``get_registry()`` builds the registry once per process. Names are unique per kind; a duplicate
or an unknown name raises :class:`RegistryError` listing what is registered. A plugin that fails
to import or whose hook raises is recorded in ``Registry.failures`` with its name and reason and
the others still load.
"""

from __future__ import annotations

import importlib
import importlib.metadata as md
from dataclasses import dataclass, field
from typing import Any, Callable

import pluggy

from . import hookspecs
from .compat import removed, removed_message
from .errors import RegistryError

__all__ = ["KINDS", "PLURAL", "Entry", "PluginInfo", "Registry", "get_registry", "reset_registry", "load_robot",
           "BUILTINS"]

#: Registry kinds and the hook that fills each.
KINDS = {
    "domain": "empc_register_domains",
    "policy": "empc_register_policies",
    "responder": "empc_register_responders",
    "observer": "empc_register_observers",
    "robot": "empc_register_robots",
    "executor": "empc_register_executors",
    "estimator": "empc_register_estimators",
    "driver": "empc_register_drivers",
    "camera": "empc_register_cameras",
    "segmenter": "empc_register_segmenters",
    "skill_estimator": "empc_register_skill_estimators",
    "command": "empc_register_commands",
}

PLURAL = {"domain": "domains", "policy": "policies", "responder": "responders", "observer": "observers",
          "robot": "robots", "executor": "executors", "estimator": "estimators",
          "driver": "drivers", "camera": "cameras", "segmenter": "segmenters",
          "skill_estimator": "skill estimators", "command": "commands"}


@dataclass(frozen=True)
class Entry:
    """One registered factory: its kind, name and the plugin that registered it."""

    kind: str
    name: str
    factory: Callable[..., Any]
    plugin: str

    @property
    def options_model(self):
        """The pydantic model validating this factory's options, or ``None``."""
        return getattr(self.factory, "Options", None)


@dataclass
class PluginInfo:
    """A plugin as ``empc plugins`` shows it."""

    name: str
    version: str
    source: str
    registers: dict[str, list[str]] = field(default_factory=dict)
    error: str | None = None


class Registry:
    """Every registered domain, policy, responder, observer, robot, executor, estimator, driver, camera,
    segmenter, skill estimator and command."""

    def __init__(self) -> None:
        self._entries: dict[str, dict[str, Entry]] = {kind: {} for kind in KINDS}
        self.plugins: dict[str, PluginInfo] = {}

    @property
    def failures(self) -> list[PluginInfo]:
        """Plugins that failed to import or whose hook raised."""
        return [p for p in self.plugins.values() if p.error]

    def add(self, kind: str, name: str, factory: Callable[..., Any], plugin: str) -> None:
        """Register ``factory`` as ``name``; refuse an empty, non-string or duplicate name."""
        if kind not in self._entries:
            raise RegistryError(f"unknown registry kind {kind!r}; kinds are {sorted(KINDS)}")
        if not isinstance(name, str) or not name:
            raise RegistryError(f"plugin {plugin!r} registered a {kind} with an invalid name {name!r}")
        if not callable(factory):
            raise RegistryError(f"plugin {plugin!r} registered {kind} {name!r} with a non-callable factory")
        existing = self._entries[kind].get(name)
        if existing is not None:
            raise RegistryError(
                f"{kind} {name!r} is registered twice: by {existing.plugin!r} and by {plugin!r}"
            )
        self._entries[kind][name] = Entry(kind, name, factory, plugin)

    def names(self, kind: str) -> list[str]:
        """Registered names of ``kind``, sorted."""
        return sorted(self._entries[kind])

    def get(self, kind: str, name: str) -> Entry:
        """The entry ``name`` of ``kind``; an unknown name lists the registered ones."""
        try:
            return self._entries[kind][name]
        except KeyError:
            known = ", ".join(self.names(kind)) or "none"
            broken = "".join(f"; plugin {p.name!r} failed to load ({p.error}), so nothing it registers is "
                             "available: fix it and check with `empc plugins`" for p in self.failures)
            former = removed(name, "registered name")
            renamed = f" ({removed_message(name, 'registered name')})" if former is not None else ""
            raise RegistryError(f"unknown {kind} {name!r}{renamed}; registered {PLURAL[kind]}: {known}{broken}") from None

    def create(self, kind: str, name: str, options: Any = None, *args: Any) -> Any:
        """Build ``name`` of ``kind``: validate ``options`` with the factory's ``Options`` model
        (pydantic ``ValidationError`` propagates for the caller to place in a file) and call it."""
        entry = self.get(kind, name)
        model = entry.options_model
        if model is not None:
            options = options if isinstance(options, model) else model.model_validate(options or {})
        elif options is None:
            options = {}
        return entry.factory(options, *args)


def _plugin_manager() -> pluggy.PluginManager:
    pm = pluggy.PluginManager("empc")
    pm.add_hookspecs(hookspecs.EmpcSpec)
    return pm


BUILTINS = "empc_core.builtins"
"""The core's own plugin, loaded by name first, as an entry point's plugin is after it: the
registry depends on no plugin, the core's own included (it sits above the whole core)."""


def _load(registry: Registry, entry_points: list | None = None) -> None:
    pm = _plugin_manager()
    pm.register(importlib.import_module(BUILTINS), name="empc")
    version = md.version("empc") if _installed("empc") else "source"
    registry.plugins["empc"] = PluginInfo("empc", version, "built-in")

    eps = md.entry_points(group="empc") if entry_points is None else entry_points
    for ep in eps:
        dist = getattr(ep, "dist", None)
        info = PluginInfo(ep.name, dist.version if dist else "unknown", ep.value)
        registry.plugins[ep.name] = info
        try:
            module = ep.load()
        except Exception as exc:  # a broken plugin must not take the others down
            info.error = f"import failed: {type(exc).__name__}: {exc}"
            continue
        problem = _misspelled_hooks(pm, module)
        if problem:
            info.error = problem
        try:
            pm.register(module, name=ep.name)
        except Exception as exc:  # pluggy refused a hook implementation
            info.error = f"{type(exc).__name__}: {exc}"
            continue


    for kind, hook_name in KINDS.items():
        for impl in getattr(pm.hook, hook_name).get_hookimpls():
            info = registry.plugins[impl.plugin_name]

            def register(name, factory, _kind=kind, _plugin=impl.plugin_name):
                registry.add(_kind, name, factory, _plugin)

            try:
                impl.function(register)
            except Exception as exc:  # reported by `empc plugins`; other plugins go on
                info.error = f"hook {hook_name} raised {type(exc).__name__}: {exc}"
    for kind, entries in registry._entries.items():
        for entry in entries.values():
            names = registry.plugins[entry.plugin].registers.setdefault(kind, [])
            if entry.name not in names:
                names.append(entry.name)


def _misspelled_hooks(pm: pluggy.PluginManager, module: Any) -> str:
    """What in ``module`` looks like an empc hook but is none: an ``@hookimpl`` or an
    ``empc_register*`` function whose name is not one of the hooks (e.g. ``empc_register_domain``).
    pluggy's ``check_pending`` finds the first kind across all plugins; this names the plugin,
    and the plugin's correctly named hooks still register."""
    hooks = set(KINDS.values())
    wrong = sorted(name for name in dir(module)
                   if name not in hooks and callable(getattr(module, name, None))
                   and (name.startswith("empc_register") or pm.parse_hookimpl_opts(module, name) is not None))
    if not wrong:
        return ""
    return (f"{', '.join(wrong)} {'is' if len(wrong) == 1 else 'are'} not an empc hook (misspelled?); "
            f"the hooks are {', '.join(sorted(hooks))}")


def _installed(dist: str) -> bool:
    try:
        md.version(dist)
        return True
    except md.PackageNotFoundError:
        return False


_REGISTRY: Registry | None = None


def get_registry() -> Registry:
    """The process-wide registry, built on first use."""
    global _REGISTRY
    if _REGISTRY is None:
        registry = Registry()
        _load(registry)
        _REGISTRY = registry
    return _REGISTRY


def load_robot(name: str, **options: Any) -> Any:
    """The robot registered as ``name`` (a :class:`~empc_core.robots.KinematicChain`), built with
    ``options``; an unknown name lists the registered robots."""
    return get_registry().get("robot", name).factory(**options)


def reset_registry() -> None:
    """Forget the registry so that the next ``get_registry()`` rediscovers plugins (tests, or
    after installing a plugin in the same process)."""
    global _REGISTRY
    _REGISTRY = None
