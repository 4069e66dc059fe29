"""The core's layers only point down: a module imports from its own unit, from a unit of a lower
layer, and never from a higher one nor from another unit of its own layer.

``LAYERS`` is the one written order (``docs/architecture.md`` refers to it). Each entry is a
unit: a module or a package of ``empc_core``, named relative to it (``"drivers.preflight"``
overrides ``"drivers"`` for that one module: the most specific name wins). A module that no unit
covers fails the test, so a new module is given its place here when it is written. Every import
counts, at the top of a module, inside a function or under ``TYPE_CHECKING``: each one is a
dependency. A plugin the registry loads by name (the built-ins, the entry points) is not imported.

The bundled plugins are above the whole core, and none of them imports another plugin.
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CORE = ROOT / "empc_core"
PLUGINS = ROOT / "plugins"

#: The core's layers, lowest first. A unit may import from the units of the layers before its own.
LAYERS: tuple[tuple[str, ...], ...] = (
    # words every module may use: errors, files written whole, YAML read safely, seeded streams,
    # the former names, Markdown tables, the operator's signals, a rank test
    ("errors",),
    ("atomic", "safe_yaml", "streams", "compat", "tables", "operator_signals", "signed_rank"),
    # the interaction types, and the events of a session log that name their forms and effects
    ("interactions",),
    ("events",),
    # the paper's models and what is measured, declared once; the defaults as YAML; kinematics;
    # Stop/Continue; a log read back; a question's pictures; the plugin hooks and their registry
    ("models", "metrics", "defaults", "robots", "run_control", "logged", "pictures", "retries", "resume",
     "hookspecs"),
    ("safety", "plugins", "drivers.motion"),
    # what a driver is handed and does; what a domain fills in, and its optional members
    ("drivers.base",),
    ("domain",),
    ("capabilities",),
    # the kinds a plugin registers, each against that contract; the run config
    ("control", "estimators", "responders", "observers", "contract", "yaml_domain", "drivers", "perception",
     "executors", "config"),
    ("components",),
    # one run (its fresh or resumed steps), and a run built from its config
    ("session", "resumed"),
    ("runner",),
    ("testing",),
    # the participant's tablet; the fake robot to rehearse on; the commands on one run or one decision
    ("tablet", "rehearse", "drivers.preflight", "planning", "bench", "shards"),
    # the operator's monitor, and a log's export: they read the same logs and pictures, not each other
    ("viz", "export"),
    # many runs: the user study (with the gaze it records), sweeps, the paper's experiments
    ("study", "gaze", "sweep"),
    ("experiments",),
    # the core's own plugin, and the command
    ("builtins",),
    ("cli",),
)

#: Units of one layer that form one piece (they import each other): a unit named here may import the others.
ONE_PIECE: tuple[frozenset[str], ...] = (
    frozenset({"session", "resumed"}),        # a run, and how its steps begin when it resumes a cut one
    frozenset({"study", "gaze"}),             # the user study and the gaze it records
)


def _layer_of() -> dict[str, int]:
    return {unit: i for i, layer in enumerate(LAYERS) for unit in layer}


def unit_of(module: str) -> str | None:
    """The unit of ``module`` (``"empc_core.drivers.ros2"`` → ``"drivers"``), or None if none is
    declared; ``empc_core`` itself is its own unit ``""``."""
    layers = _layer_of()
    parts = module.split(".")[1:]
    for n in range(len(parts), 0, -1):
        name = ".".join(parts[:n])
        if name in layers:
            return name
    return "" if not parts else None


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(rel[:-1] if rel[-1] == "__init__" else rel)


@functools.lru_cache(maxsize=None)
def _imports(path: Path, package: str) -> list[tuple[int, str]]:
    """Every ``(line, module)`` ``path`` imports, relative imports resolved against ``package``;
    ``from x import y`` counts ``x.y`` too, since ``y`` may be a module."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            found.append((node.lineno, module))
            found += [(node.lineno, f"{module}.{a.name}") for a in node.names if a.name != "*"]
    return found


def _package(path: Path) -> str:
    name = _module_name(path)
    return name if path.name == "__init__.py" else name.rsplit(".", 1)[0]


def _core_modules() -> list[Path]:
    return sorted(p for p in CORE.rglob("*.py") if "static" not in p.parts)


def _known(module: str) -> bool:
    """Whether ``module`` is a module or package of the core (not a name inside one)."""
    rel = Path(*module.split("."))
    return (ROOT / rel).with_suffix(".py").is_file() or (ROOT / rel / "__init__.py").is_file()


def upward_imports(extra: dict[str, list[tuple[int, str]]] | None = None) -> list[str]:
    """Every import of the core that breaks the layer order, as ``"file:line: a (layer i) imports
    b (layer j)"``; ``extra`` adds imports to a module by name (for this test's own check)."""
    layers = _layer_of()
    offences = []
    for path in _core_modules():
        module = _module_name(path)
        unit = unit_of(module)
        where = path.relative_to(ROOT)
        imports = [*_imports(path, _package(path)), *(extra or {}).get(module, [])]
        for line, target in imports:
            if not target.startswith("empc_core.") or not _known(target):
                continue
            other = unit_of(target)
            if unit is None or other is None or unit in ("", other) or other == "":
                continue
            if any({unit, other} <= piece for piece in ONE_PIECE):
                continue
            if layers[other] > layers[unit]:
                offences.append(f"{where}:{line}: {unit} (layer {layers[unit]}) imports {target} (layer {layers[other]}, "
                                "above it)")
            elif layers[other] == layers[unit]:
                offences.append(f"{where}:{line}: {unit} imports {target}: {other} is in its own layer {layers[unit]} "
                                "(units of one layer are independent)")
    return sorted(set(offences))


def test_every_core_module_has_a_layer():
    missing = [str(p.relative_to(ROOT)) for p in _core_modules() if unit_of(_module_name(p)) is None]
    assert not missing, "give these modules a unit in LAYERS: " + ", ".join(missing)


def test_each_unit_is_named_once():
    units = [u for layer in LAYERS for u in layer]
    assert len(units) == len(set(units))


def test_the_core_imports_only_down():
    offences = upward_imports()
    assert not offences, f"{len(offences)} imports against the layer order:\n" + "\n".join(offences)


@pytest.mark.parametrize(("module", "target", "unit", "other"), [
    ("empc_core.domain", "empc_core.drivers.simulated", "domain", "drivers"),   # the contract reaching a driver
    ("empc_core.pictures.marks", "empc_core.tablet.question", "pictures", "tablet"),  # pictures are below the tablet
    ("empc_core.errors", "empc_core.plugins", "errors", "plugins"),
    ("empc_core.robots.chain", "empc_core.plugins", "robots", "plugins"),
])
def test_an_upward_import_is_caught(module, target, unit, other):
    layers = _layer_of()
    assert upward_imports() == []
    offences = upward_imports({module: [(1, target)]})
    assert offences == [f"{module.replace('.', '/')}.py:1: {unit} (layer {layers[unit]}) imports {target} "
                        f"(layer {layers[other]}, above it)"]


def test_an_import_between_units_of_one_layer_is_caught():
    layers = _layer_of()
    assert layers["viz"] == layers["export"]
    offences = upward_imports({"empc_core.viz.monitor": [(7, "empc_core.export.pictures")]})
    assert offences == [f"empc_core/viz/monitor.py:7: viz imports empc_core.export.pictures: export is in its "
                        f"own layer {layers['viz']} (units of one layer are independent)"]


def test_unit_of_takes_the_most_specific_name():
    assert unit_of("empc_core.drivers.ros2") == "drivers"
    assert unit_of("empc_core.drivers.preflight") == "drivers.preflight"
    assert unit_of("empc_core.tablet.static") == "tablet"
    assert unit_of("empc_core") == ""


def test_relative_imports_are_resolved(tmp_path):
    probe = CORE / "viz" / "state.py"
    targets = {t for _, t in _imports(probe, _package(probe))}
    assert "empc_core.logged" in targets and "empc_core.viz.curves" in targets


def test_no_bundled_plugin_imports_another():
    packages = {p.name for d in PLUGINS.iterdir() if d.is_dir() for p in d.iterdir()
                if p.is_dir() and (p / "__init__.py").is_file()}
    offences = []
    for package in sorted(packages):
        for path in sorted(PLUGINS.rglob(f"{package}/**/*.py")):
            tree = ast.parse(path.read_text(encoding="utf-8"))
            for node in ast.walk(tree):
                names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                         else [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else [])
                for n in names:
                    if n.split(".")[0] in packages - {package}:
                        offences.append(f"{path.relative_to(ROOT)}:{node.lineno}: {package} imports {n}")
    assert packages >= {"empc_feeding", "empc_hair_grooming", "empc_assembly"}
    assert not offences, "\n".join(offences)
