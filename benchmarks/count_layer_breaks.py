"""How many imports of a checkout break the layer order of tests/test_layers.py (the closing
note's "upward imports, before and after").

    .venv/bin/python benchmarks/count_layer_breaks.py /path/to/another/checkout

Reads that checkout's ``empc_core`` (and its bundled plugins) with this checkout's ``LAYERS``;
a former module of the checkout that no unit covers is named, and ``deprecation.py`` (the former
``compat.py``) is put in compat's layer.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import test_layers as layers  # noqa: E402


def main(root: Path) -> int:
    layers.ROOT, layers.CORE, layers.PLUGINS = root, root / "empc_core", root / "plugins"
    layers.LAYERS = tuple(layer + (("deprecation",) if "compat" in layer else ()) for layer in layers.LAYERS)
    missing = [str(p.relative_to(root)) for p in layers._core_modules() if layers.unit_of(layers._module_name(p)) is None]
    core = layers.upward_imports()
    packages = {p.name for d in layers.PLUGINS.iterdir() if d.is_dir() for p in d.iterdir() if (p / "__init__.py").is_file()}
    plugin = []
    for package in sorted(packages):
        for path in sorted(layers.PLUGINS.rglob(f"{package}/**/*.py")):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if isinstance(node, ast.ImportFrom) and not node.level and node.module \
                        and node.module.split(".")[0] in packages - {package}:
                    plugin.append(f"{path.relative_to(root)}:{node.lineno}: {package} imports {node.module}")
    print(f"{root}: {len(core)} core imports against the layers, {len(plugin)} between bundled plugins"
          + (f"; modules without a unit: {', '.join(missing)}" if missing else ""))
    for line in core + plugin:
        print("  " + line)
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1] if len(sys.argv) > 1 else ".").resolve()))
