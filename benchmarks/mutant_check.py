"""Run one test file against many mutmut mutants quickly, in one process (docs/testing.md).

``mutmut run`` gives each mutant every test that covers it, in a fresh process; for
``empc_core/session.py`` that is most of the suite, and a full run takes hours on two cores.
This script answers a narrower question fast: which of the named mutants does *this test file*
kill? It runs every test function of the file (parametrised ones once per value; ``caplog`` is
the only fixture it provides) with each mutant switched on through mutmut's trampoline, in the
mutants' tree that ``mutmut run`` generated, and stops at a mutant's first failing test or after
20 s. A mutant it kills is killed by the suite (the file is part of it); one it does not kill
may still be killed by other tests. Check a kill in a fresh process with
``MUTANT_UNDER_TEST=<name> python -m pytest -x <file>`` from the same directory.

Usage, from the mutants' tree (e.g. ``build/mutate-<commit>/mutants``) with the test file copied
into its ``tests/``, mutant names one a line on stdin::

    python ../../../benchmarks/mutant_check.py tests/test_session_mutants.py < names.txt

Prints ``<name> killed <test> (<error>)`` or ``<name> survives`` per mutant.
"""

from __future__ import annotations

import contextlib
import importlib.util
import inspect
import logging
import signal
import sys

__all__ = ["main"]


class _Caplog:
    """Enough of pytest's ``caplog`` for ``at_level`` and ``records``."""

    def __init__(self) -> None:
        self.records: list[logging.LogRecord] = []

    @contextlib.contextmanager
    def at_level(self, level: int, logger: str | None = None):
        handler = logging.Handler()
        handler.emit = self.records.append  # type: ignore[method-assign]
        target = logging.getLogger(logger)
        old = target.level
        target.addHandler(handler)
        target.setLevel(level)
        try:
            yield
        finally:
            target.removeHandler(handler)
            target.setLevel(old)


def _calls(path: str) -> list[tuple[str, object, dict]]:
    """``(name, function, kwargs)`` for every test of the file at ``path``."""
    spec = importlib.util.spec_from_file_location("mutant_check_tests", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    calls = []
    for name, fn in vars(module).items():
        if not name.startswith("test_") or not callable(fn):
            continue
        params = [m for m in getattr(fn, "pytestmark", []) if m.name == "parametrize"]
        if params:
            argname, values = params[0].args[0], params[0].args[1]
            calls += [(f"{name}[{v}]", fn, {argname: v}) for v in values]
        else:
            calls.append((name, fn, {"caplog": None} if "caplog" in inspect.signature(fn).parameters else {}))
    return calls


def _timeout(*_) -> None:
    raise TimeoutError("more than 20 s")


def main(argv: list[str]) -> int:
    sys.path.insert(0, ".")
    from mutmut.mutation.trampoline import set_mutant_under_test

    calls = _calls(argv[1])
    signal.signal(signal.SIGALRM, _timeout)
    for line in sys.stdin:
        mutant = line.strip()
        if not mutant:
            continue
        set_mutant_under_test(mutant)
        verdict = "survives"
        for name, fn, kwargs in calls:
            if "caplog" in kwargs:
                kwargs = {"caplog": _Caplog()}
            signal.alarm(20)
            try:
                fn(**kwargs)
            except BaseException as exc:  # any failure, error or hang kills the mutant
                verdict = f"killed {name} ({type(exc).__name__})"
                break
            finally:
                signal.alarm(0)
        print(mutant, verdict, flush=True)
    set_mutant_under_test("")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
