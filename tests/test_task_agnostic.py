"""The core stays task-agnostic: it imports no plugin and names no domain's skills or queries."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from empc_core.domain import DomainContext
from empc_core.plugins import get_registry

CORE = Path(__file__).resolve().parents[1] / "empc_core"


def _plugin_vocabulary() -> tuple[set[str], set[str]]:
    """Top-level packages of every installed plugin, and the skill and query names of every
    domain they register (built with its default options)."""
    reg = get_registry()
    packages = {info.source.split(".")[0] for name, info in reg.plugins.items() if name != "empc"}
    words: set[str] = set()
    for name in reg.names("domain"):
        entry = reg.get("domain", name)
        if entry.plugin == "empc":
            continue
        domain = reg.create("domain", name, {}, DomainContext(steps=3))
        words |= set(domain.skills.names) | set(domain.queries.names)
    return packages, words


def test_plugins_are_installed_for_this_check():
    packages, words = _plugin_vocabulary()
    assert "empc_feeding" in packages and {"skewer", "draw_points"} <= words


@pytest.mark.slow
def test_core_imports_no_plugin_and_names_no_domain_vocabulary():
    packages, words = _plugin_vocabulary()
    offences = []
    for path in sorted(CORE.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            elif isinstance(node, ast.Constant) and isinstance(node.value, str):
                if node.value in words:
                    offences.append(f"{path.relative_to(CORE.parent)}:{node.lineno} names {node.value!r}")
                continue
            else:
                continue
            for n in names:
                if n.split(".")[0] in packages:
                    offences.append(f"{path.relative_to(CORE.parent)}:{node.lineno} imports {n}")
    assert not offences, "\n".join(offences)
