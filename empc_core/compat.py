"""Every former name, in one place: those of the plugin API that keep working until a removal
version, and those removed, which are refused with the name to use.

The plugin API is what ``docs/plugin-api.md`` documents (its modules' ``__all__``). A plugin
written against the docs of an earlier release keeps working: each name it was told to use and
that has since been renamed is an :class:`OldName` of :data:`OLD_NAMES`, which works as before
and warns (a :class:`FutureWarning`, shown by default) until the version :data:`REMOVAL`. Every
other former name (internal modules, command-line options, config keys and registered names a
person typed) is a :class:`Removed` of :data:`REMOVED`: using it is an error that names the new
one. ``CHANGELOG.md`` records both.

A module whose former names are attributes answers for them with
``def __getattr__(name): return compat.old_attribute(__name__, name)``; the places that read a
former keyword, attribute, key or option call :func:`warn_old` or :func:`removed`.
"""

from __future__ import annotations

import importlib
import importlib.abc
import sys
import warnings
from dataclasses import dataclass
from typing import Any, Literal

__all__ = ["REMOVAL", "OldName", "Removed", "OLD_NAMES", "REMOVED", "old", "old_attribute", "warn_old",
           "removed", "removed_message", "refuse_removed_modules", "OLD_KEYS", "has_old_keys",
           "rename_old_keys"]

REMOVAL = "1.0.0"
"""The release from which the names of :data:`OLD_NAMES` stop working."""


@dataclass(frozen=True)
class OldName:
    """A former name of the plugin API that still works (and warns) until :data:`REMOVAL`.

    Attributes:
        old: the former name as a plugin wrote it (``"empc_core.domain.QueryType"``).
        new: what to write instead.
        kind: ``"name"`` (a module attribute, looked up by :func:`old_attribute`), ``"keyword"``,
            ``"attribute"``, ``"override"`` (a method a plugin overrode) or ``"config key"``.
        since: the release that renamed it.
    """

    old: str
    new: str
    kind: Literal["name", "keyword", "attribute", "override", "config key"]
    since: str = "0.1.0"

    @property
    def message(self) -> str:
        return f"{self.old} is deprecated and goes in {REMOVAL}: use {self.new}"


@dataclass(frozen=True)
class Removed:
    """A former name that is no longer read: using it is an error naming ``new``.

    Attributes:
        old: as it was written (``"--user-profile"``, ``"estimator oracle"``, a module path).
        new: what to write instead.
        kind: ``"module"``, ``"option"`` (of the command line), ``"config key"`` or ``"registered name"``.
        since: the release that removed it.
    """

    old: str
    new: str
    kind: Literal["module", "option", "config key", "registered name"]
    since: str = "0.2.0"


OLD_NAMES: tuple[OldName, ...] = (
    OldName("empc_core.domain.QueryType", "empc_core.interactions.InteractionType (also importable from "
            "empc_core.domain)", "name"),
    OldName("empc_core.domain.AnswerKind", "empc_core.interactions.Form", "name"),
    OldName("empc_core.domain.ANSWER_KINDS", "empc_core.interactions.FORMS", "name"),
    OldName("empc_core.robots.load_robot", "empc_core.plugins.load_robot", "name"),
    OldName("InteractionType(answer_kind=...)", "InteractionType(form=...)", "keyword"),
    OldName("InteractionType.answer_kind", "InteractionType.form", "attribute"),
    OldName("Domain.query_request (overridden)", "a @empc_core.domain.content(name) method per interaction type",
            "override"),
    OldName("answer_kind: (an interaction type's key in a domain's options or YAML)", "form:", "config key"),
    # the session's former names
    OldName("empc_core.session.UserProfile", "empc_core.session.UserTargets", "name"),
    OldName("Session(engagement_estimator=f)", "Session(estimator=f), f(EstimatorContext) (context.params)", "keyword"),
    OldName("Session(user_profile=...)", "Session(estimator_state=...)", "keyword"),
    OldName("Session.user_profile", "Session.estimator_state", "attribute"),
)
"""The plugin API's former names that keep working until :data:`REMOVAL`."""

_KEY_ENTRIES = {"answer_kind": "answer_kind: (an interaction type's key in a domain's options or YAML)"}

_NEW_OBJECTS = {
    "empc_core.domain.QueryType": ("empc_core.interactions", "InteractionType"),
    "empc_core.domain.AnswerKind": ("empc_core.interactions", "Form"),
    "empc_core.domain.ANSWER_KINDS": ("empc_core.interactions", "FORMS"),
    "empc_core.robots.load_robot": ("empc_core.plugins", "load_robot"),
    "empc_core.session.UserProfile": ("empc_core.session", "UserTargets"),
}
"""Where the object of each former module attribute now lives (imported when it is asked for)."""

REMOVED: tuple[Removed, ...] = (
    Removed("empc_core.experiments.metrics", "empc_core.metrics", "module"),
    Removed("empc_core.experiments.study", "empc_core.experiments.simulation (StudyConfig → SimulationConfig, "
            "load_study_config → load_simulation_config, study_jobs → simulation_jobs, run_study → run_simulation, "
            "PAPER_STUDY → PAPER_SIMULATION)", "module"),
    Removed("empc_core.viz.tablet", "empc_core.tablet", "module"),
    Removed("empc_core.estimators.oracle", "empc_core.estimators.true_state (OracleEstimator → "
            "TrueStateEstimator)", "module"),
    Removed("empc_core.drivers.fake_robot", "empc_core.rehearse.fake_robot", "module"),
    Removed("empc_core.drivers.rehearsal", "empc_core.rehearse.rehearsal", "module"),
    Removed("empc_core.drivers.fake_watchdog", "empc_core.rehearse.fake_watchdog", "module"),
    Removed("empc_core.export.log", "empc_core.logged", "module"),
    Removed("empc_core.tablet.aids", "empc_core.pictures.aids", "module"),
    Removed("empc_core.tablet.marks", "empc_core.pictures.marks", "module"),
    Removed("empc_core.deprecation", "empc_core.compat (warn_moved, DeprecatedOption: the former names are listed "
            "there)", "module"),
    Removed("--user-profile", "--estimator-state", "option"),
    Removed("--study", "--simulation-study", "option"),
    Removed("oracle", "true_state", "registered name"),
    Removed("targets.oracle_share", "targets.true_state_share", "config key"),
)
"""Former names that are refused, each with what to use instead."""


def old(name: str) -> OldName:
    """The entry of :data:`OLD_NAMES` whose ``old`` is ``name`` (KeyError if none)."""
    for entry in OLD_NAMES:
        if entry.old == name:
            return entry
    raise KeyError(name)


def warn_old(name: str, stacklevel: int = 3, where: str = "") -> None:
    """Warn (``FutureWarning``) that the former name ``name`` of :data:`OLD_NAMES` is used
    (``where``: who used it, put first)."""
    warnings.warn((f"{where}: " if where else "") + old(name).message, FutureWarning, stacklevel=stacklevel)


def old_attribute(module: str, name: str) -> Any:
    """A module's ``__getattr__``: the object a former name ``module.name`` stands for, with a
    warning; any other name raises the usual ``AttributeError``."""
    key = f"{module}.{name}"
    if key not in _NEW_OBJECTS:
        raise AttributeError(f"module {module!r} has no attribute {name!r}")
    warn_old(key)
    where, attribute = _NEW_OBJECTS[key]
    return getattr(importlib.import_module(where), attribute)


OLD_KEYS = {"answer_kind": "form"}
"""Former config keys of the plugin API (each an :data:`OLD_NAMES` entry of kind ``config key``)."""


def has_old_keys(tree: Any) -> bool:
    """Whether ``tree`` (parsed YAML or JSON) holds a former key of :data:`OLD_KEYS` anywhere."""
    if isinstance(tree, dict):
        return any(k in OLD_KEYS for k in tree) or any(has_old_keys(v) for v in tree.values())
    if isinstance(tree, list):
        return any(has_old_keys(v) for v in tree)
    return False


def rename_old_keys(tree: Any) -> Any:
    """``tree`` (parsed YAML or JSON) with every former key of :data:`OLD_KEYS` renamed, with a
    warning; a mapping that has both names keeps them when they agree and is refused
    (``ValueError``) when they differ. Returns ``tree`` itself when it has no former key."""
    if isinstance(tree, list):
        items = [rename_old_keys(v) for v in tree]
        return items if any(a is not b for a, b in zip(items, tree)) else tree
    if not isinstance(tree, dict):
        return tree
    out = {k: rename_old_keys(v) for k, v in tree.items()}
    for former, new in OLD_KEYS.items():
        if former in out:
            warn_old(_KEY_ENTRIES[former], stacklevel=4)
            value = out.pop(former)
            if out.setdefault(new, value) != value:
                raise ValueError(f"{new} {out[new]!r} and {former} {value!r} (its former name) differ")
    if out.keys() == tree.keys() and all(out[k] is tree[k] for k in tree):
        return tree
    return out


def removed(old_name: str, kind: str | None = None) -> Removed | None:
    """The entry of :data:`REMOVED` for ``old_name`` (of ``kind`` when given), or None."""
    for entry in REMOVED:
        if entry.old == old_name and (kind is None or entry.kind == kind):
            return entry
    return None


def removed_message(old_name: str, kind: str | None = None) -> str:
    """``"X was removed in V: use Y"`` for a former name of :data:`REMOVED`."""
    entry = removed(old_name, kind)
    if entry is None:
        raise KeyError(old_name)
    return f"{entry.old} was removed in {entry.since}: use {entry.new}"


class _RemovedModules(importlib.abc.MetaPathFinder):
    """Last on ``sys.meta_path``: a module of :data:`REMOVED` that no other finder found is
    refused with the module to import instead."""

    def find_spec(self, fullname: str, path: Any = None, target: Any = None) -> None:
        if removed(fullname, "module") is not None:
            raise ModuleNotFoundError(removed_message(fullname, "module"), name=fullname)
        return None


def refuse_removed_modules() -> None:
    """Make importing a removed module an error naming its new place (``empc_core`` does it on import)."""
    if not any(isinstance(f, _RemovedModules) for f in sys.meta_path):
        sys.meta_path.append(_RemovedModules())
