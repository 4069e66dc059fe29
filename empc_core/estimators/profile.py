"""The estimator's saved state of a person on disk (``empc run --estimator-state FILE``, formerly
``--user-profile``): what it learned of them, not their targets. JSON, written atomically.

The estimator hands it over as ``profile()`` and gets it back as ``EstimatorContext.profile``
(the plugin contract's names, ``docs/plugin-api.md``)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ..atomic import write_text_atomic
from ..errors import ConfigError

__all__ = ["read_profile", "write_profile"]


def read_profile(path: str | Path) -> dict[str, Any] | None:
    """The state saved at ``path``, or ``None`` when there is none yet (a first session)."""
    p = Path(path)
    if not p.exists():
        return None
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ConfigError(f"{p}: not a readable estimator state ({exc})") from None
    if not isinstance(data, dict) or "estimator" not in data:
        raise ConfigError(f"{p}: not an estimator state (a JSON object with an 'estimator' key)")
    return data


def write_profile(path: str | Path, profile: dict[str, Any]) -> None:
    """Write ``profile`` to ``path`` atomically (complete or absent, never half written)."""
    write_text_atomic(path, json.dumps(profile) + "\n")
