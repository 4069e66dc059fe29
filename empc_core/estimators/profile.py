"""Per-user estimator state on disk (``empc run --user-profile FILE``): JSON, written atomically."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ..atomic import write_text_atomic
from ..errors import ConfigError

__all__ = ["read_profile", "write_profile"]


def read_profile(path: str | Path) -> dict[str, Any] | None:
    """The profile saved at ``path``, or ``None`` when there is none yet (a first session)."""
    p = Path(path)
    if not p.exists():
        return None
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ConfigError(f"{p}: not a readable user profile ({exc})") from None
    if not isinstance(data, dict) or "estimator" not in data:
        raise ConfigError(f"{p}: not a user profile (a JSON object with an 'estimator' key)")
    return data


def write_profile(path: str | Path, profile: dict[str, Any]) -> None:
    """Write ``profile`` to ``path`` atomically (complete or absent, never half written)."""
    write_text_atomic(path, json.dumps(profile) + "\n")
