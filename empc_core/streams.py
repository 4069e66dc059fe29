"""Keyed random streams: ``stream(*key)`` gives a generator whose draws depend on the key alone.

The session draws every attempt's world randomness from ``(seed, t, attempt)`` so that every
policy meets the same skill outcomes (common random numbers). Building a fresh numpy generator
per attempt costs about 20 µs through ``SeedSequence``; setting the state of one PCG64 from a
128-bit BLAKE2 hash of the key costs about 4 µs, which matters over the study's ~10⁶ attempts.
"""

from __future__ import annotations

import hashlib

import numpy as np

__all__ = ["KeyedStream"]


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

    def stream(self, *key: int) -> np.random.Generator:
        """The generator positioned at ``key``."""
        self._gen.bit_generator.state = {
            "bit_generator": "PCG64",
            "state": {"state": self.seed_for(*key), "inc": self._inc},
            "has_uint32": 0,
            "uinteger": 0,
        }
        return self._gen
