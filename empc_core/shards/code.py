"""The code a rollout runs, as one digest: part of every shard's name, so a shard computed by
other code is never resumed.

A package version says little while a package is being edited (an editable install keeps its
version through every edit), so the name of a shard also carries a digest of the source of
every package a rollout can run: the core (``empc_core``, with ``empc_watchdog``, the
robot-side watchdog's package it ships and whose names its driver reads) and the top-level
package of every installed plugin, each file's path and bytes (Python and the YAML data it reads). It covers
more than a rollout needs (an edit to the tablet changes it too): a shard is then computed
again, never reused stale.
"""

from __future__ import annotations

import hashlib
import importlib.util
from functools import lru_cache
from pathlib import Path
from typing import Iterable

__all__ = ["CODE_SUFFIXES", "package_dirs", "code_digest", "rollout_packages", "rollout_code_digest"]

CODE_SUFFIXES = (".py", ".yaml", ".yml", ".json")
"""The files of a package that make up the code a rollout runs (its data files included)."""


def package_dirs(modules: Iterable[str]) -> list[Path]:
    """The folders of the top-level packages of ``modules`` (``"empc_feeding.plugin"`` →
    the folder of ``empc_feeding``), each once, in order; modules that are not packages on
    disk are skipped."""
    seen: list[Path] = []
    for module in modules:
        top = module.split(":")[0].split(".")[0]
        spec = importlib.util.find_spec(top)
        if spec is None or not spec.submodule_search_locations:
            continue
        for location in spec.submodule_search_locations:
            path = Path(location).resolve()
            if path not in seen:
                seen.append(path)
    return seen


def code_digest(folders: Iterable[Path]) -> str:
    """SHA-256 (hex) of every code file under ``folders``: each file's path relative to its
    folder, and its bytes, in sorted order; caches and compiled files are not code."""
    digest = hashlib.sha256()
    for folder in folders:
        folder = Path(folder)
        files = sorted(p for p in folder.rglob("*") if p.is_file() and p.suffix in CODE_SUFFIXES
                       and "__pycache__" not in p.parts)
        digest.update(folder.name.encode() + b"\0")
        for path in files:
            digest.update(path.relative_to(folder).as_posix().encode() + b"\0")
            digest.update(hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()


def rollout_packages() -> list[str]:
    """The modules whose top-level packages a rollout can run: the core, the watchdog's package
    it ships and every installed plugin's."""
    from ..plugins import get_registry

    return ["empc_core", "empc_watchdog"] + [info.source for name, info in sorted(get_registry().plugins.items())
                                             if info.source != "built-in"]


@lru_cache(maxsize=1)
def rollout_code_digest() -> str:
    """:func:`code_digest` of :func:`rollout_packages` (computed once per process)."""
    return code_digest(package_dirs(rollout_packages()))
