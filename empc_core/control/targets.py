"""Which of the user's targets a policy reads (``g_des``, ``τ_w``), and what stands in the
decision state for one it says it does not read.

A policy that never reads ``g_des`` (AlwaysQuery, WorkloadAware, E-MPC without its engagement
cost, ...) behaves the same for every ``g_des``: its runs with different ``g_des`` are the same
run, and only their metrics differ. A command that runs many conditions uses this to simulate
such a run once (``empc_core/shards/trajectories.py``). The promise is checked on every run: the
session hands the policy an :class:`UnreadTarget` in place of each target it left out, and any
use of it (arithmetic, comparison, ``float()``, hashing, formatting, a numpy operation) raises
:class:`~empc_core.errors.PluginContractError` naming the policy and the target.
"""

from __future__ import annotations

from typing import Any, Iterable, NoReturn

from ..errors import PluginContractError

__all__ = ["TARGETS", "UnreadTarget", "targets_read"]

#: The user's targets a decision state carries: ``g_des`` (desired engagement) and ``tau_w``
#: (workload threshold ``τ_w``).
TARGETS: frozenset[str] = frozenset({"g_des", "tau_w"})


def targets_read(policy: Any) -> frozenset[str]:
    """``policy.targets_read`` checked against :data:`TARGETS` (every target when the policy
    does not say: the safe default for a policy written before the attribute existed).

    Raises:
        PluginContractError: ``targets_read`` is not a set of names from :data:`TARGETS`.
    """
    reads = getattr(policy, "targets_read", TARGETS)
    if type(reads) is frozenset and reads <= TARGETS:  # the common case, checked at every run's start
        return reads
    name = getattr(policy, "name", type(policy).__name__)
    if isinstance(reads, str) or not isinstance(reads, Iterable):
        raise PluginContractError(f"policy {name!r}: targets_read must be a set of target names from "
                                  f"{sorted(TARGETS)}, got {reads!r}")
    reads = frozenset(reads)
    unknown = sorted(str(r) for r in reads - TARGETS)
    if unknown:
        raise PluginContractError(f"policy {name!r}: targets_read names {unknown}, which are not targets of the "
                                  f"decision state; allowed: {sorted(TARGETS)}")
    return reads


class UnreadTarget:
    """Stands for ``DecisionState.<target>`` when the policy's ``targets_read`` leaves it out.

    Every use raises :class:`~empc_core.errors.PluginContractError`; ``repr`` alone works (for
    tracebacks and debuggers)."""

    __slots__ = ("target", "policy", "reads")
    __array_priority__ = 1e6  # numpy defers to the reflected operators below, which refuse

    def __init__(self, target: str, policy: str, reads: frozenset[str]):
        self.target, self.policy, self.reads = target, policy, reads

    def __getattr__(self, name: str) -> NoReturn:  # (only for names the object does not have)
        if name.startswith("__"):  # protocols probed by copy, pickle, inspect: not a use
            raise AttributeError(name)
        self._refuse()

    def __repr__(self) -> str:
        return f"<{self.target}: not read by policy {self.policy!r}>"

    def _refuse(self, *args: Any, **kwargs: Any) -> NoReturn:
        raise PluginContractError(
            f"policy {self.policy!r} used DecisionState.{self.target}, but its targets_read "
            f"({sorted(self.reads)}) leaves {self.target!r} out: add {self.target!r} to the policy's "
            "targets_read (docs/plugin-api.md); results computed with the promise broken would be wrong")

    __float__ = __int__ = __index__ = __bool__ = __complex__ = _refuse
    __floor__ = __ceil__ = __round__ = __trunc__ = _refuse
    __add__ = __radd__ = __sub__ = __rsub__ = __mul__ = __rmul__ = _refuse
    __truediv__ = __rtruediv__ = __floordiv__ = __rfloordiv__ = __mod__ = __rmod__ = _refuse
    __pow__ = __rpow__ = __neg__ = __pos__ = __abs__ = __divmod__ = __rdivmod__ = _refuse
    __and__ = __rand__ = __or__ = __ror__ = __xor__ = __rxor__ = __invert__ = _refuse
    __lshift__ = __rlshift__ = __rshift__ = __rrshift__ = _refuse
    __iter__ = __len__ = __getitem__ = __contains__ = _refuse
    __lt__ = __le__ = __gt__ = __ge__ = __eq__ = __ne__ = __hash__ = _refuse
    __str__ = __format__ = _refuse
    __array__ = __array_ufunc__ = __array_function__ = _refuse
