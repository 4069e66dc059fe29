"""Reading YAML that people write: refused, never guessed, when it is too big, not UTF-8, nested
too deeply, an alias bomb, has a key twice, or a number that is not finite.

* Only ``true`` / ``false`` are booleans (the YAML 1.2 core schema): ``g_des: yes`` stays the
  string ``"yes"`` and is refused by validation instead of becoming 1.0.
* A key given twice in one mapping is an error naming both lines.
* Aliases may repeat at most :data:`MAX_NODES` nodes in all once expanded (a "billion laughs"
  document is refused before anything is built), and nesting may go :data:`MAX_DEPTH` deep.
* ``.nan`` and ``.inf`` anywhere are refused with their key path.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import yaml

from .errors import ConfigError

__all__ = ["MAX_BYTES", "MAX_NODES", "MAX_DEPTH", "load_yaml_text", "load_yaml_file", "check_finite"]

MAX_BYTES = 4 * 1024 * 1024
MAX_NODES = 200_000
MAX_DEPTH = 64


class _Loader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 booleans (only true/false)."""


_Loader.yaml_implicit_resolvers = {
    key: [(tag, regexp) for tag, regexp in resolvers if tag != "tag:yaml.org,2002:bool"]
    for key, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.copy().items()
}
_Loader.add_implicit_resolver("tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"),
                              list("tTfF"))


def _expanded_size(root: yaml.Node, source: str) -> None:
    """Refuse a node graph that expands past :data:`MAX_NODES` nodes or :data:`MAX_DEPTH` levels
    (aliases share nodes in the graph, so this costs one visit per distinct node)."""
    sizes: dict[int, int] = {}

    def size(node: yaml.Node, depth: int) -> int:
        if depth > MAX_DEPTH:
            raise ConfigError(f"{source}: line {node.start_mark.line + 1}: nested more than {MAX_DEPTH} levels deep")
        key = id(node)
        if key in sizes:
            return sizes[key]
        sizes[key] = 0  # a recursive alias counts once more than the budget allows below
        if isinstance(node, yaml.SequenceNode):
            total = 1 + sum(size(child, depth + 1) for child in node.value)
        elif isinstance(node, yaml.MappingNode):
            total = 1 + sum(size(k, depth + 1) + size(v, depth + 1) for k, v in node.value)
        else:
            total = 1
        if total > MAX_NODES:
            raise ConfigError(f"{source}: more than {MAX_NODES} values once its aliases are expanded "
                              "(a document that repeats itself through aliases); write the values out")
        sizes[key] = total
        return total

    size(root, 0)


def _duplicates(node: yaml.Node, source: str, path: str = "") -> None:
    if isinstance(node, yaml.MappingNode):
        seen: dict[Any, int] = {}
        for key_node, value_node in node.value:
            key = key_node.value if isinstance(key_node, yaml.ScalarNode) else None
            line = key_node.start_mark.line + 1
            if key is not None and key in seen:
                raise ConfigError(f"{source}: line {line}: key {path + key!r} is given twice "
                                  f"(first on line {seen[key]}); keep one")
            if key is not None:
                seen[key] = line
            _duplicates(value_node, source, f"{path}{key}." if key is not None else path)
    elif isinstance(node, yaml.SequenceNode):
        for i, child in enumerate(node.value):
            _duplicates(child, source, f"{path.rstrip('.')}[{i}].")


def check_finite(data: Any, source: str, path: str = "") -> None:
    """Refuse NaN and ±inf anywhere in ``data``, naming the key path."""
    if isinstance(data, float) and not math.isfinite(data):
        raise ConfigError(f"{source}: {path.rstrip('.') or '(top level)'}: {data} is not a finite number; "
                          "give a finite value")
    if isinstance(data, dict):
        for key, value in data.items():
            check_finite(value, source, f"{path}{key}.")
    elif isinstance(data, list):
        for i, value in enumerate(data):
            check_finite(value, source, f"{path.rstrip('.')}[{i}].")


def load_yaml_text(text: str, source: str) -> Any:
    """The YAML document in ``text`` under the rules of this module (``source`` names it in errors)."""
    try:
        loader = _Loader(text)
    except yaml.YAMLError as exc:  # e.g. a control character the YAML reader refuses
        raise ConfigError(f"{source}: invalid YAML: {exc}") from None
    try:
        try:
            root = loader.get_single_node()
        except RecursionError:
            raise ConfigError(f"{source}: nested too deeply to read") from None
        if root is None:
            return None
        _expanded_size(root, source)
        _duplicates(root, source)
        data = loader.construct_document(root)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{source}: invalid YAML: {exc}") from None
    finally:
        loader.dispose()
    check_finite(data, source)
    return data


def load_yaml_file(path: str | Path, max_bytes: int = MAX_BYTES) -> Any:
    """The YAML document in the file at ``path`` (at most ``max_bytes``, UTF-8)."""
    p = Path(path)
    try:
        if p.is_dir():
            raise ConfigError(f"{p}: is a directory; give a YAML file")
        size = p.stat().st_size
        if size > max_bytes:
            raise ConfigError(f"{p}: {size} bytes is larger than the {max_bytes} bytes a YAML input may have")
        raw = p.read_bytes()
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read: {exc.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise ConfigError(f"{p}: line {line}: not UTF-8 text (byte {exc.start}: {raw[exc.start]:#04x}); "
                          "save the file as UTF-8") from None
    return load_yaml_text(text, str(p))
