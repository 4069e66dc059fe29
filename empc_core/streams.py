"""Keyed random streams: ``stream(*key)`` gives a generator whose draws depend on the key alone.

The session draws every attempt's world randomness from ``(seed, t, attempt)`` so that every
policy meets the same skill outcomes (common random numbers). Building a fresh numpy generator
per attempt costs about 20 µs through ``SeedSequence``; setting the state of one PCG64 from a
128-bit BLAKE2 hash of the key costs about 4 µs, which matters over the study's ~10⁶ attempts.
The hash of a key is remembered per process (a study meets the same ``(seed, t, attempt)`` in
every condition), so a repeated key costs a dictionary look-up and the state's assignment.
"""

from __future__ import annotations

import hashlib

import numpy as np

__all__ = ["KeyedStream"]

#: Generator states remembered per process, by (purpose, key); emptied when it reaches this size.
_CACHE_SIZE = 1 << 14
_STATES: dict[tuple, dict] = {}


class KeyedStream:
    """One reusable generator, re-positioned for each key.

    The generator returned by :meth:`stream` is valid until the next call on the same object:
    callers draw from it at once and do not keep it."""

    def __init__(self, purpose: str):
        self._purpose = purpose.encode()
        self._gen = np.random.Generator(np.random.PCG64(0))
        self._inc = self._gen.bit_generator.state["state"]["inc"]

    def seed_for(self, *key: int) -> int:
        """A 128-bit integer derived from the purpose and ``key``."""
        h = hashlib.blake2b(self._purpose + b":" + ",".join(map(str, key)).encode(), digest_size=16)
        return int.from_bytes(h.digest(), "little")

    def _state(self, key: tuple) -> dict:
        """The PCG64 state of ``key`` (remembered per process for keys of ints: another type with
        an equal value, ``True`` or ``1.0`` for ``1``, hashes to another seed)."""
        for part in key:
            if type(part) is not int:
                return self._fresh(key)
        cache_key = (self._purpose, self._inc, key)
        state = _STATES.get(cache_key)
        if state is None:
            if len(_STATES) >= _CACHE_SIZE:
                _STATES.clear()
            state = _STATES[cache_key] = self._fresh(key)
        return state

    def _fresh(self, key: tuple) -> dict:
        return {"bit_generator": "PCG64", "state": {"state": self.seed_for(*key), "inc": self._inc},
                "has_uint32": 0, "uinteger": 0}

    def stream(self, *key: int) -> np.random.Generator:
        """The generator positioned at ``key``."""
        self._gen.bit_generator.state = self._state(key)
        return self._gen
