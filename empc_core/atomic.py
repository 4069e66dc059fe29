"""Atomic file output: a result is either complete or absent, never half written."""

from __future__ import annotations

import csv
import io
import os
import tempfile
from pathlib import Path
from typing import Iterable, Sequence

from .errors import ConfigError

__all__ = ["write_text_atomic", "write_bytes_atomic", "write_csv_atomic", "MANIFEST", "begin_outputs",
           "finish_outputs"]

MANIFEST = "MANIFEST.json"


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``path``, fsync it, then rename it over ``path``."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", dir=p.parent)
    try:
        os.fchmod(fd, 0o666 & ~_umask())  # as open() would make it (0644 under umask 022), not 0600
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text_atomic(path: str | Path, text: str) -> None:
    write_bytes_atomic(path, text.encode("utf-8"))


def write_csv_atomic(path: str | Path, header: Sequence[str], rows: Iterable[Sequence],
                     full_precision: bool = False) -> None:
    """A CSV with ``header``; floats are written with 6 decimals (``full_precision``: as
    ``repr``, which reads back to the same float), ``None`` as an empty cell."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    fmt = repr if full_precision else (lambda v: f"{v:.6f}")
    for row in rows:
        w.writerow(["" if v is None else (fmt(float(v)) if isinstance(v, float) else v) for v in row])
    write_text_atomic(path, buf.getvalue())


def begin_outputs(out: str | Path) -> Path:
    """Start writing a folder of results: create it and remove its ``MANIFEST.json``, so that
    until :func:`finish_outputs` the folder does not look complete (an older complete run's
    files may still be there, or a killed run's half)."""
    folder = Path(out)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        (folder / MANIFEST).unlink(missing_ok=True)
        probe = folder / f".{MANIFEST}.probe"
        probe.write_bytes(b"")  # a read-only folder or a full disk is found now, not after the work
        probe.unlink()
    except OSError as exc:
        raise ConfigError(f"{folder}: cannot write results here: {exc.strerror}; choose another --out") from None
    return folder


def finish_outputs(out: str | Path, command: str, files: Iterable[str]) -> None:
    """Write ``MANIFEST.json`` last: the command, when it finished, and each file with its
    SHA-256. A folder of results is complete when, and only when, it has one."""
    import hashlib
    import json
    import time

    folder = Path(out)
    listing = {name: hashlib.sha256((folder / name).read_bytes()).hexdigest() for name in sorted(files)}
    manifest = {"complete": True, "command": command,
                "finished_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "files": listing}
    write_text_atomic(folder / MANIFEST, json.dumps(manifest, indent=2) + "\n")
