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
