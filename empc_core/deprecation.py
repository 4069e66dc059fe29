"""Former names that keep working: a module that moved, a command-line option renamed.

A module left at its former path re-exports the new one's names and calls :func:`warn_moved`
(a :class:`FutureWarning`, which Python shows by default); a renamed option keeps its former
spelling as a :class:`DeprecatedOption`, which stores into the new option's value and says on
stderr which name to use. Both are listed in ``docs/plugin-api.md`` (modules) and
``docs/cli.md`` (options).
"""

from __future__ import annotations

import argparse
import sys
import warnings
from typing import Any

__all__ = ["warn_moved", "DeprecatedOption"]


def warn_moved(old: str, new: str, what: str = "") -> None:
    """Warn that module ``old`` is deprecated and its names are in ``new`` (``what``: why, or
    which names changed), with a :class:`FutureWarning`; called at the top level of ``old``."""
    warnings.warn(f"{old} is deprecated: import from {new}" + (f" ({what})" if what else ""),
                  FutureWarning, stacklevel=3)


class DeprecatedOption(argparse.Action):
    """A command-line option's former name: ``parser.add_argument("--old", dest=<the new
    option's dest>, action=DeprecatedOption, new="--new", ...)``. Takes the same value as the new
    option, stores it where the new one does and prints ``note: --old is deprecated: use --new``
    on stderr (the command goes on)."""

    def __init__(self, option_strings: list[str], dest: str, new: str, **kwargs: Any):
        self.new = new
        help_text = kwargs.pop("help", None) or f"deprecated: the former name of {new}"
        super().__init__(option_strings, dest, help=help_text, **kwargs)

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
                 option_string: str | None = None) -> None:
        print(f"note: {option_string} is deprecated: use {self.new} (the same value)", file=sys.stderr)
        setattr(namespace, self.dest, values)
