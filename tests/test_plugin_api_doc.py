"""docs/plugin-api.md stays the whole contract: every public name of the domain interfaces, of
the test kit (empc_core.testing) and every hook has a section, every dataclass field is named in
it, and every example runs."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest

import empc_core.domain as domain
import empc_core.testing as testing
from empc_core.hookspecs import EmpcSpec

DOC = (Path(__file__).resolve().parents[1] / "docs" / "plugin-api.md").read_text(encoding="utf-8")
HOOKS = sorted(name for name in vars(EmpcSpec) if name.startswith("empc_register"))
NAMES = sorted(domain.__all__) + HOOKS + ["hookimpl", "DefaultedOptions", "package_yaml"] + sorted(testing.__all__)


def section(name: str) -> str:
    match = re.search(rf"^### `{re.escape(name)}`\n(.*?)(?=^##)", DOC + "\n## end", re.S | re.M)
    return match.group(1) if match else ""


@pytest.mark.parametrize("name", NAMES)
def test_every_public_name_has_a_section(name):
    assert section(name).strip(), f"docs/plugin-api.md has no section '### `{name}`'"


@pytest.mark.parametrize("name", [n for n in domain.__all__ if dataclasses.is_dataclass(getattr(domain, n))])
def test_every_field_of_a_dataclass_is_documented_in_its_section(name):
    text = section(name)
    for field in dataclasses.fields(getattr(domain, name)):
        assert f"`{field.name}`" in text, f"{name}.{field.name} is not documented in docs/plugin-api.md"


EXAMPLES = re.findall(r"```python\n(.*?)```", DOC, re.S)


@pytest.mark.parametrize("code", EXAMPLES, ids=[f"example{i}" for i in range(len(EXAMPLES))])
def test_every_example_runs(code):
    exec(compile(code, "docs/plugin-api.md", "exec"), {"__name__": "plugin_api_example"})


def test_the_domain_methods_are_documented():
    text = section("Domain")
    for method in ("task_plan", "prepare_attempt", "query_request", "execute", "on_stop", "on_continue"):
        assert f"`{method}(" in text, method


def _api_table() -> dict[str, set[str] | None]:
    """The table of § "What a plugin may import and override": module → its names, or None for
    a module marked *all* (its whole ``__all__``)."""
    body = DOC.split("## What a plugin may import and override", 1)[1].split("\n## ", 1)[0]
    rows = re.findall(r"^\| `(empc_core[\w.]*)` \| (.*) \|$", body, re.M)
    assert rows, "the plugin API table is missing"
    table = {}
    for module, names in rows:
        listed = set(re.findall(r"`(\w+)`", names))
        table[module] = None if names.startswith("*all*") else listed
    return table


def test_the_plugin_api_table_names_what_each_module_exports():
    import importlib

    table = _api_table()
    assert {"empc_core.domain", "empc_core.interactions", "empc_core.testing", "empc_core.hookspecs"} <= set(table)
    for module, names in table.items():
        exported = set(importlib.import_module(module).__all__)
        if names is None:
            listed = set(re.findall(r"`(\w+)`", re.search(rf"^\| `{re.escape(module)}` \| (.*) \|$", DOC,
                                                             re.M).group(1)))
            assert listed <= exported, (module, listed - exported)
        else:
            assert names <= exported, f"{module} does not export {sorted(names - exported)}"


def _core_imports(tree) -> set[tuple[str, str]]:
    import ast

    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("empc_core") and not node.level:
            found |= {(node.module, a.name) for a in node.names}
    return found


def _allowed(table, module: str, name: str) -> bool:
    if module not in table:
        return False
    return table[module] is None or name in table[module]


def test_the_examples_and_the_bundled_plugins_import_only_the_plugin_api():
    import ast

    table = _api_table()
    outside = set()
    for code in EXAMPLES:
        outside |= {f"docs/plugin-api.md: {m}.{n}" for m, n in _core_imports(ast.parse(code))
                    if not _allowed(table, m, n) and (m, n) not in {("empc_core", "compat"), ("empc_core.domain", "QueryType")}}
    root = Path(__file__).resolve().parents[1]
    plugins = sorted(root.glob("plugins/*/empc_*/**/*.py"))
    assert len(plugins) > 30
    for path in plugins:
        outside |= {f"{path.relative_to(root)}: {m}.{n}" for m, n in _core_imports(ast.parse(path.read_text("utf-8")))
                    if not _allowed(table, m, n)}
    assert not outside, "\n".join(sorted(outside))


def test_a_name_outside_the_table_is_caught():
    table = _api_table()
    assert _allowed(table, "empc_core.domain", "Domain") and _allowed(table, "empc_core.plugins", "load_robot")
    assert not _allowed(table, "empc_core.plugins", "get_registry") and not _allowed(table, "empc_core.session", "Session")
