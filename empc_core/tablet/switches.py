"""How a person who cannot tap precisely works the tablet: the keyboard's Stop key and switch
scanning.

Switch interfaces (a USB or Bluetooth box with one or two big buttons, Android Switch Access,
a head or foot switch) present themselves to the page as key presses; the common defaults are
Space / Enter and ``1`` / ``2``. The page scans the controls of the screen it shows (Stop first
in every cycle), highlighting one at a time:

* ``one_switch`` (auto-scan): the highlight moves by itself every ``interval_s``; any switch
  (any of ``move_keys`` and ``select_keys``) chooses the highlighted control.
* ``two_switch`` (step scan): a ``move_keys`` press moves the highlight to the next control, a
  ``select_keys`` press chooses it.

:data:`STOP_KEY` stops the robot from anywhere on the page, whatever is focused or scanned. It
is Escape: no switch interface sends it by default (they send Space, Enter, digits, arrows or
function keys), it is never typed as part of an answer, and a keyboard has it alone in its
corner. So it can never be a switch's key: a configuration naming it is refused.
"""

from __future__ import annotations

import re
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

__all__ = ["STOP_KEY", "NAMED_KEYS", "ScanOptions", "key_value"]

STOP_KEY = "Escape"

# Key names a configuration may use, as the browser's KeyboardEvent.key spells them (Space is
# " " there; configurations say "Space"). A single letter, digit or sign stands for itself.
NAMED_KEYS: tuple[str, ...] = (
    "Space", "Enter", "Tab", "Backspace", "ArrowUp", "ArrowDown", "ArrowLeft", "ArrowRight", "PageUp",
    "PageDown", "Home", "End", *[f"F{n}" for n in range(1, 13)])

_SINGLE = re.compile(r"[!-~]")  # one printable ASCII character other than the space


def key_value(name: str) -> str:
    """The ``KeyboardEvent.key`` of a configured key ``name`` (``"Space"`` → ``" "``)."""
    return " " if name == "Space" else name


def _check_key(name: object, field: str) -> str:
    if isinstance(name, int) and not isinstance(name, bool) and 0 <= name <= 9:
        name = str(name)  # YAML reads `select_keys: [Enter, 2]` with a number 2
    if not isinstance(name, str):
        raise ValueError(f"{field}: {name!r} is not a key name; use one of {', '.join(NAMED_KEYS)} or a single "
                         "letter, digit or sign")
    if name == STOP_KEY:
        raise ValueError(f"{field}: {STOP_KEY} is the tablet's Stop key and cannot be a switch (a switch press "
                         "must never stop the robot by accident, nor a Stop be taken for a switch press)")
    if name in NAMED_KEYS or _SINGLE.fullmatch(name):
        return name.lower() if len(name) == 1 else name
    raise ValueError(f"{field}: {name!r} is not a key name; use one of {', '.join(NAMED_KEYS)} or a single "
                     "letter, digit or sign (KeyboardEvent.key, e.g. '1')")


class ScanOptions(BaseModel):
    """Switch scanning on the participant's tablet (see the module docstring)."""

    model_config = ConfigDict(extra="forbid")

    mode: Literal["off", "one_switch", "two_switch"] = Field(
        "off", description="off; one_switch: the highlight moves by itself, any switch chooses; two_switch: one "
                           "switch moves, the other chooses")
    interval_s: float = Field(1.5, ge=0.5, le=5.0,
                              description="one_switch: how long the highlight stays on each control [s]")
    move_keys: list[str] = Field(["Space", "1"], min_length=1,
                                 description="two_switch: the keys that move the highlight (one_switch: they choose)")
    select_keys: list[str] = Field(["Enter", "2"], min_length=1, description="the keys that choose the highlighted control")

    @field_validator("mode", mode="before")
    @classmethod
    def _off(cls, mode: object) -> object:
        return "off" if mode is False else mode  # YAML reads `mode: off` as false

    @field_validator("move_keys", "select_keys", mode="before")
    @classmethod
    def _keys(cls, keys: object, info) -> object:
        if not isinstance(keys, list):
            return keys  # pydantic says what a list of keys is
        return [_check_key(k, f"scan.{info.field_name}") for k in keys]

    @model_validator(mode="after")
    def _apart(self) -> "ScanOptions":
        both = sorted(set(self.move_keys) & set(self.select_keys))
        if both:
            raise ValueError(f"scan: {both} are both move_keys and select_keys; a key either moves the highlight "
                             "or chooses")
        return self

    def view(self) -> dict:
        """What the page needs (JSON): the mode, the interval [s], the keys as KeyboardEvent.key."""
        return {"mode": self.mode, "interval_s": self.interval_s,
                "move": [key_value(k) for k in self.move_keys], "select": [key_value(k) for k in self.select_keys],
                "names": {"move": list(self.move_keys), "select": list(self.select_keys)}}
