"""The finite-horizon E-MPC problem (paper eq. 5–7, ``paper-notes`` §4) as arrays.

Actions are indexed ``0..A−1`` with ``0`` the no-query action ``[0, 0]``. Prediction step
``l = 0..L−1`` is task step ``t + l``; the stage cost after applying ``q_{t+l}`` is::

    w_g·(g_des − g_{t+l})² + λ_w·max(0, w_{t+l} − τ_w)²

(``w_g = 0`` for NoEngagementTrack, ``λ_w = 0`` for NoWorkloadCst). The task-success
constraint enters as ``allowed[l]``: the actions feasible at step ``l``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError, InfeasibleProblemError

__all__ = ["MPCProblem", "Evaluation", "evaluate"]

#: What problems with the same kernel and loads, or the same kernel and history, share: the
#: arrays of :meth:`MPCProblem.lag_contributions` and :meth:`MPCProblem.history_workload`
#: (read-only), computed once per process by the same operations; each emptied at this size.
_MEMO_SIZE = 1 << 14
_LAG_CONTRIBUTIONS: dict[tuple, np.ndarray] = {}
_HISTORY_WORKLOADS: dict[tuple, np.ndarray] = {}
#: The contents of (loads, impacts, allowed, kernel) that passed :class:`MPCProblem`'s checks.
_CHECKED_ARRAYS: set[tuple] = set()


def forget() -> None:
    """Empty this module's memories (results never depend on them)."""
    for memo in (_LAG_CONTRIBUTIONS, _HISTORY_WORKLOADS, _CHECKED_ARRAYS):
        memo.clear()


@dataclass(frozen=True, eq=False)
class MPCProblem:
    """One E-MPC optimisation.

    Attributes:
        loads: ``q_a = [q_d, q_rd]`` per action, shape (A, 2); row 0 is the no-query ``[0, 0]``.
        impacts: ``K(q_a)`` per action, shape (A,) (entry 0 unused).
        allowed: feasible actions per prediction step, bool shape (L, A).
        g_tk: engagement at the last query ``g_{t_k}`` ∈ [0, 1].
        age: ``t − t_k`` at the current step [steps] (0 when a query was already asked in it).
        step_decay: ``exp(−λ_g·seconds_per_step)``.
        kernel: workload weights ``w_j``, shape (H, 2).
        bias: ``γ·w_init + w_0``.
        history: past actions, shape (H, 2): ``history[0]`` is what was already asked in the
            current step, ``history[m]`` is ``q_{t−m}``.
        g_des, tau_w: the user's desired engagement and workload threshold.
        w_engagement: weight of the engagement term (1, or 0 for NoEngagementTrack).
        lambda_w: weight of the workload term (``λ_w``, or 0 for NoWorkloadCst).
        expected_loads: ``E[q]`` the plan does not choose but expects at each prediction step,
            shape (L, 2) (the retry-aware prediction: the expected forced query of retries), or
            ``None`` (the paper's one-attempt prediction). Step ``m``'s load is expected unless
            its action is in ``retry_exempt[m]`` (a task-assistive query makes the retry
            unneeded), and adds ``w_{l−m}ᵀ expected_loads[m]`` to the workload at step ``l ≥ m``.
        retry_exempt: bool shape (L, A), the actions that prevent step ``m``'s expected load
            (``None``: none does).
    """

    loads: np.ndarray
    impacts: np.ndarray
    allowed: np.ndarray
    g_tk: float
    age: int
    step_decay: float
    kernel: np.ndarray
    bias: float
    history: np.ndarray
    g_des: float
    tau_w: float
    w_engagement: float = 1.0
    lambda_w: float = 100.0
    expected_loads: np.ndarray | None = None
    retry_exempt: np.ndarray | None = None

    def __post_init__(self) -> None:
        loads = np.asarray(self.loads, dtype=float)
        impacts = np.asarray(self.impacts, dtype=float)
        allowed = np.asarray(self.allowed, dtype=bool)
        kernel = np.asarray(self.kernel, dtype=float)
        history = np.asarray(self.history, dtype=float)
        a = loads.shape[0]
        # The arrays' checks, remembered by their contents: a controller builds thousands of
        # problems from the same loads, impacts, feasible rows and kernel (the scalars and the
        # history are checked every time).
        key = (loads.shape, loads.tobytes(), impacts.shape, impacts.tobytes(), allowed.shape, allowed.tobytes(),
               kernel.shape, kernel.tobytes())
        checked = key in _CHECKED_ARRAYS
        if not checked:
            # (the arrays' own .any(): the same tests as np.any at a third of the cost)
            if loads.shape != (a, 2) or a < 1 or (loads[0] != 0).any():
                raise ConfigError(f"loads must have shape (A, 2) with row 0 = [0, 0], got {loads.shape}")
            if (loads < 0).any():
                raise ConfigError("loads q_d, q_rd must be ≥ 0")
            if impacts.shape != (a,) or ((impacts < 0) | (impacts > 1)).any():
                raise ConfigError(f"impacts must have shape ({a},) with values in [0, 1]")
            if allowed.ndim != 2 or allowed.shape[1] != a or allowed.shape[0] < 1:
                raise ConfigError(f"allowed must have shape (L, {a}), got {allowed.shape}")
            if kernel.ndim != 2 or kernel.shape[1] != 2 or (kernel < 0).any():
                raise ConfigError("kernel must have shape (H, 2) with weights ≥ 0")
        if history.shape != kernel.shape:
            raise ConfigError(f"history must have the kernel's shape {kernel.shape}, got {history.shape}")
        if not 0.0 <= self.g_tk <= 1.0 or not 0.0 <= self.g_des <= 1.0:
            raise ConfigError(f"g_tk and g_des must lie in [0, 1], got {self.g_tk}, {self.g_des}")
        if self.w_engagement < 0 or self.lambda_w < 0:
            raise ConfigError(f"cost weights must be ≥ 0, got w_engagement={self.w_engagement}, lambda_w={self.lambda_w}")
        if self.age < 0 or not 0.0 < self.step_decay <= 1.0:
            raise ConfigError("age must be ≥ 0 and step_decay in (0, 1]")
        if not checked:
            if not allowed.any(axis=1).all():
                bad = int(np.flatnonzero(~allowed.any(axis=1))[0])
                raise InfeasibleProblemError(f"no feasible action at prediction step {bad}")
            if len(_CHECKED_ARRAYS) >= _MEMO_SIZE:
                _CHECKED_ARRAYS.clear()
            _CHECKED_ARRAYS.add(key)
        extra = None
        if self.expected_loads is not None:
            extra = np.asarray(self.expected_loads, dtype=float)
            if extra.shape != (allowed.shape[0], 2) or np.any(extra < 0) or not np.all(np.isfinite(extra)):
                raise ConfigError(f"expected_loads must have shape ({allowed.shape[0]}, 2) with values ≥ 0")
            extra.setflags(write=False)
            object.__setattr__(self, "expected_loads", extra)
            exempt = (np.zeros(allowed.shape, dtype=bool) if self.retry_exempt is None
                      else np.asarray(self.retry_exempt, dtype=bool))
            if exempt.shape != allowed.shape:
                raise ConfigError(f"retry_exempt must have the shape of allowed {allowed.shape}, got {exempt.shape}")
            exempt.setflags(write=False)
            object.__setattr__(self, "retry_exempt", exempt)
        for name, value in (("loads", loads), ("impacts", impacts), ("allowed", allowed),
                            ("kernel", kernel), ("history", history)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def n_actions(self) -> int:
        return self.loads.shape[0]

    @property
    def horizon(self) -> int:
        return self.allowed.shape[0]

    def lag_contributions(self) -> np.ndarray:
        """``C[d, a] = w_dᵀ q_a``: what action ``a`` adds to the workload ``d`` steps later,
        shape (L, A) (zero beyond the kernel's length); read-only, computed once."""
        c = self.__dict__.get("_lag")
        if c is None:
            key = (self.kernel.tobytes(), self.kernel.shape, self.loads.tobytes(), self.horizon)
            c = _LAG_CONTRIBUTIONS.get(key)
            if c is None:
                c = np.zeros((self.horizon, self.n_actions))
                n = min(self.horizon, self.kernel.shape[0])
                c[:n] = self.kernel[:n] @ self.loads.T
                c.setflags(write=False)
                if len(_LAG_CONTRIBUTIONS) >= _MEMO_SIZE:
                    _LAG_CONTRIBUTIONS.clear()
                _LAG_CONTRIBUTIONS[key] = c
            self.__dict__["_lag"] = c
        return c

    def retry_contributions(self) -> np.ndarray:
        """``R[m, d, a]``: the expected retry workload that action ``a`` at step ``m`` leaves
        ``d`` steps later, ``w_dᵀ expected_loads[m]`` unless ``a`` is exempt, shape (L, L, A);
        zeros without ``expected_loads``; read-only, computed once."""
        r = self.__dict__.get("_retry")
        if r is None:
            r = np.zeros((self.horizon, self.horizon, self.n_actions))
            if self.expected_loads is not None:
                n = min(self.horizon, self.kernel.shape[0])
                per_lag = self.expected_loads @ self.kernel[:n].T  # [m, d]
                r[:, :n, :] = per_lag[:, :, None] * (~self.retry_exempt)[:, None, :]
            r.setflags(write=False)
            self.__dict__["_retry"] = r
        return r

    def history_workload(self) -> np.ndarray:
        """Workload at each prediction step from the past alone (plus the bias), shape (L,):
        ``bias + Σ_m w_{l+m}ᵀ history[m]``; read-only, computed once."""
        out = self.__dict__.get("_hist_w")
        if out is None:
            key = (self.kernel.tobytes(), self.kernel.shape, self.history.tobytes(), self.bias, self.horizon)
            out = _HISTORY_WORKLOADS.get(key)
            if out is None:
                products = self.kernel @ self.history.T  # [j, m] = w_jᵀ history[m]
                n = min(self.horizon, self.kernel.shape[0])
                out = np.full(self.horizon, self.bias)
                out[:n] += [products.diagonal(-l).sum() for l in range(n)]
                out.setflags(write=False)
                if len(_HISTORY_WORKLOADS) >= _MEMO_SIZE:
                    _HISTORY_WORKLOADS.clear()
                _HISTORY_WORKLOADS[key] = out
            self.__dict__["_hist_w"] = out
        return out


@dataclass(frozen=True, eq=False)
class Evaluation:
    """Predicted trajectories of action sequences, all shape (N, L) but ``cost`` (N,)."""

    cost: np.ndarray
    engagement: np.ndarray
    workload: np.ndarray
    engagement_cost: np.ndarray
    workload_cost: np.ndarray


def evaluate(problem: MPCProblem, sequences: np.ndarray) -> Evaluation:
    """Predict ``g``, ``w`` and the cost of each action sequence (shape (N, L), ints) without
    checking feasibility."""
    seq = np.asarray(sequences, dtype=np.intp)
    n, length = seq.shape
    contrib = problem.lag_contributions()
    retry = problem.retry_contributions()
    hist_w = problem.history_workload()
    g_tk = np.full(n, problem.g_tk)
    age = np.full(n, problem.age)
    future_w = np.zeros((n, length))
    g = np.empty((n, length))
    w = np.empty((n, length))
    for l in range(length):
        a_l = seq[:, l]
        queried = a_l != 0
        decay = problem.step_decay**age
        g_l = decay * g_tk + np.where(queried, (1.0 - decay) * problem.impacts[a_l], 0.0)
        g_tk = np.where(queried, g_l, g_tk)
        age = np.where(queried, 1, age + 1)
        future_w[:, l:] += contrib[: length - l, a_l].T + retry[l][: length - l, a_l].T
        g[:, l] = g_l
        w[:, l] = hist_w[l] + future_w[:, l]
    eng = problem.w_engagement * (problem.g_des - g) ** 2
    wl = problem.lambda_w * np.maximum(0.0, w - problem.tau_w) ** 2
    return Evaluation(eng.sum(axis=1) + wl.sum(axis=1), g, w, eng, wl)
