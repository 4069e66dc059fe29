"""The hooks the docs list are the hooks of empc_core/hookspecs.py: the table of
docs/plugin-authoring.md (one row each, none more), the number it says, docs/architecture.md's
list and hookspecs' own docstring."""

from __future__ import annotations

import re
from pathlib import Path

import empc_core.hookspecs as hookspecs
from empc_core.hookspecs import EmpcSpec

DOCS = Path(__file__).resolve().parents[1] / "docs"
HOOKS = sorted(name for name in vars(EmpcSpec) if name.startswith("empc_"))
WORDS = ["zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten", "eleven", "twelve"]


def test_the_hook_table_of_plugin_authoring_is_every_hook_once():
    text = (DOCS / "plugin-authoring.md").read_text(encoding="utf-8")
    section = text[text.index("## 2. The hooks"):text.index("## 3.")]
    rows = re.findall(r"^\| `(empc_\w+)` \|", section, re.M)
    assert sorted(rows) == HOOKS and len(rows) == len(set(rows))
    assert f"the whole contract: {WORDS[len(HOOKS)]} hooks" in section


def test_architecture_and_the_hookspecs_docstring_count_and_name_every_hook():
    text = " ".join((DOCS / "architecture.md").read_text(encoding="utf-8").split())
    listed = set(re.findall(r"`(empc_register_\w+)`", text[text.index("`hookspecs.py` defines"):][:600]))
    assert listed == set(HOOKS)
    assert f"{WORDS[len(HOOKS)]} registration hooks" in hookspecs.__doc__
