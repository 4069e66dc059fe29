"""Vectorised exhaustive search of the E-MPC problem: the reference the solver is checked
against (tests and ``empc bench``). Cost grows as ``A^L``; keep it for small problems."""

from __future__ import annotations

import math
from collections import OrderedDict
from typing import NamedTuple

import numpy as np

from .problem import MPCProblem, evaluate
from .solver import Solution, select_best

__all__ = ["enumerate_solve", "all_sequences"]

_CHUNK = 1 << 18
_SMALL = 4096

#: Products of compiled tensors with the impacts and with the lag contributions
#: (:func:`_products`): at most 128 of each, the oldest dropped first (up to 0.4 MB each for
#: the largest compiled problems, 10 kB for the paper's).
_PRODUCTS_SIZE = 128
_IMPACT_PRODUCTS: OrderedDict = OrderedDict()
_LAG_PRODUCTS: OrderedDict = OrderedDict()


def all_sequences(problem: MPCProblem, start: int = 0, stop: int | None = None) -> np.ndarray:
    """Rows ``start..stop`` of every action sequence in lexicographic order, shape (N, L),
    infeasible ones included."""
    a, n_l = problem.n_actions, problem.horizon
    stop = a**n_l if stop is None else stop
    codes = np.arange(start, stop, dtype=np.int64)
    powers = a ** np.arange(n_l - 1, -1, -1, dtype=np.int64)
    return ((codes[:, None] // powers[None, :]) % a).astype(np.intp)


class _Memo:
    """Read-only arrays by key, the least recently used dropped first once they hold more than
    ``limit`` bytes."""

    def __init__(self, limit: int):
        self.limit, self.size, self.items = limit, 0, OrderedDict()

    def get(self, key):
        found = self.items.get(key)
        if found is not None:
            self.items.move_to_end(key)
        return found

    def put(self, key, arrays: tuple) -> tuple:
        for arr in arrays:
            arr.setflags(write=False)
        self.items[key] = arrays
        self.size += sum(arr.nbytes for arr in arrays)
        while self.size > self.limit and len(self.items) > 1:
            _, dropped = self.items.popitem(last=False)
            self.size -= sum(arr.nbytes for arr in dropped)
        return arrays

    def clear(self) -> None:
        self.items.clear()
        self.size = 0


#: The compiled problems' decay-free part (sequences and ``S``, by actions, feasibility and
#: horizon) and their engagement coefficients (``P``, ``Q``, also by ``step_decay``, which an
#: estimator may change at every decision), each bounded in bytes. (One cache of all four at
#: 4096 problems held up to 0.8 GB with the particle filter's ever new ``step_decay``.)
_STRUCTURES = _Memo(64 << 20)
_COEFFICIENTS = _Memo(32 << 20)


def _compiled(n_actions: int, allowed_bytes: bytes, horizon: int, step_decay: float):
    """The feasible sequences of a small problem and the tensors that make its costs two
    contractions: with ``a = step_decay`` and initial age ``τ``,

    * ``g[n, l] = a^{τ+l}·g_{t_k} + P[n, l]·K − a^{τ}·Q[n, l]·K`` (eq. 1 unrolled: the first query
      of a sequence mixes with weight ``1 − a^{τ+i}``, later ones with ``1 − a^{gap}``),
    * ``w[n, l] = hist_w[l] + S[n, l]·C`` with ``C[d, a] = w_dᵀ q_a`` flattened.

    Read-only, remembered (:data:`_STRUCTURES`, :data:`_COEFFICIENTS`).
    """
    structure = (n_actions, allowed_bytes, horizon)
    found = _STRUCTURES.get(structure)
    seqs, s = found if found is not None else _STRUCTURES.put(structure, _structure(*structure))
    key = (*structure, step_decay)
    pq = _COEFFICIENTS.get(key)
    p, q = pq if pq is not None else _COEFFICIENTS.put(key, _engagement_coefficients(seqs, n_actions, step_decay))
    return seqs, p, q, s


def _structure(n_actions: int, allowed_bytes: bytes, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """The feasible sequences (N, L) and ``S`` (N, L, L·A) of :func:`_compiled`."""
    allowed = np.frombuffer(allowed_bytes, dtype=bool).reshape(horizon, n_actions)
    codes = np.arange(n_actions**horizon, dtype=np.int64)
    powers = n_actions ** np.arange(horizon - 1, -1, -1, dtype=np.int64)
    seqs = ((codes[:, None] // powers[None, :]) % n_actions).astype(np.intp)
    seqs = seqs[allowed[np.arange(horizon), seqs].all(axis=1)]
    n = seqs.shape[0]
    s = np.zeros((n, horizon, horizon, n_actions))
    rows = np.arange(n)
    for i in range(horizon):
        for l in range(i, horizon):
            s[rows, l, l - i, seqs[:, i]] += 1.0
    return seqs, s.reshape(n, horizon, horizon * n_actions)


def _engagement_coefficients(seqs: np.ndarray, n_actions: int, step_decay: float):
    """``P``, ``Q`` of :func:`_compiled`, shape (N, L, A), by running eq. 1 on coefficients:
    ``g_{t_k} = a^{τ+l}·g_0 + P·K − a^τ·Q·K``. Before the first query the age is ``τ + l``, so
    the first impulse ``(1 − a^{τ+l})·K`` splits into ``K`` and ``−a^τ·a^l·K``."""
    n, horizon = seqs.shape
    p = np.zeros((n, horizon, n_actions))
    q = np.zeros((n, horizon, n_actions))
    cp = np.zeros((n, n_actions))  # coefficient of K in g_{t_k}
    cq = np.zeros((n, n_actions))  # coefficient of a^τ·K in g_{t_k}
    for l, (steps, queried, onehot, seen, first) in enumerate(_coefficient_steps(seqs, n_actions)):
        d = step_decay ** steps
        new_cp = d[:, None] * cp
        new_cq = d[:, None] * cq
        new_cp += onehot * np.where(seen, 1.0 - d, 1.0)[:, None]
        new_cq += np.where(first, onehot * d[:, None], 0.0)
        p[:, l] = new_cp
        q[:, l] = new_cq
        cp = np.where(queried, new_cp, cp)
        cq = np.where(queried, new_cq, cq)
    return p, q


#: What :func:`_engagement_coefficients` reads of the sequences alone, per prediction step, by
#: the sequences' bytes (the same for every ``step_decay``; the particle filter's change at
#: almost every decision).
_COEFFICIENT_STEPS = _Memo(16 << 20)


def _coefficient_steps(seqs: np.ndarray, n_actions: int) -> tuple:
    """Per prediction step ``l``: the exponents of ``step_decay`` (steps since the last query,
    ``l`` before the first, which adds ``τ``), whether step ``l`` queries (N, 1), its one-hot
    action (zero where it does not query), whether a query came before, and whether this is the
    first query (N, 1)."""
    key = (seqs.shape, n_actions, seqs.tobytes())
    found = _COEFFICIENT_STEPS.get(key)
    if found is not None:
        return tuple(found[i:i + 5] for i in range(0, len(found), 5))
    n, horizon = seqs.shape
    age = np.zeros(n, dtype=np.intp)  # steps since the last query, excluding τ before the first
    seen = np.zeros(n, dtype=bool)
    rows = np.arange(n)
    out = []
    for l in range(horizon):
        a_l = seqs[:, l]
        queried = a_l != 0
        steps = np.where(seen, age, l)  # before the first query the age is τ + l
        onehot = np.zeros((n, n_actions))
        onehot[rows[queried], a_l[queried]] = 1.0
        out.append((steps, queried[:, None], onehot, seen.copy(), queried[:, None] & ~seen[:, None]))
        age = np.where(queried, 1, age + 1)
        seen |= queried
    _COEFFICIENT_STEPS.put(key, tuple(a for step in out for a in step))
    return tuple(out)


def enumerate_solve(problem: MPCProblem, compile_small: bool = True) -> Solution:
    """Evaluate every feasible sequence (in chunks) and return the optimum.

    With ``compile_small`` a problem of at most 4096 sequences reuses its compiled tensors
    (the cheapest exact method for the small problems the paper's study solves by the ten
    thousand); otherwise every call enumerates afresh."""
    total = problem.n_actions**problem.horizon
    if compile_small and total <= _SMALL:
        structure = (problem.n_actions, problem.allowed.tobytes(), problem.horizon)
        if problem.expected_loads is None:
            clear = _clear_optimum(problem, structure)
            if clear is not None:
                return clear
        compiled = (*structure, problem.step_decay)
        seqs, p, q, s = _compiled(*compiled)
        costs = _compiled_cost(problem, p, q, s, seqs, compiled)
        i = select_best(problem, seqs, costs)
        return Solution(tuple(seqs[i].tolist()), float(costs[i]), int(total))
    best_seq, best_cost = None, np.inf
    steps = np.arange(problem.horizon)
    for start in range(0, total, _CHUNK):
        seqs = all_sequences(problem, start, min(total, start + _CHUNK))
        seqs = seqs[problem.allowed[steps, seqs].all(axis=1)]
        if seqs.size == 0:
            continue
        costs = evaluate(problem, seqs).cost
        i = select_best(problem, seqs, costs)
        if best_seq is None:
            best_seq, best_cost = seqs[i], costs[i]
        else:
            pair = np.stack([best_seq, seqs[i]])
            j = select_best(problem, pair, np.array([best_cost, costs[i]]))
            best_seq, best_cost = pair[j], (best_cost, costs[i])[j]
    return Solution(tuple(int(x) for x in best_seq), float(best_cost), int(total))


#: Below this relative gap between the best cost and the next, :func:`_clear_optimum` leaves the
#: decision to :func:`_compiled_cost` (whose numbers, and tie rule, the recorded runs hold). It is
#: about 10⁴ times the rounding error of either computation (a few ulps of each of ``2L`` terms,
#: the workload terms ``λ_w·w²`` up to ~10³) and 10³ times the tie rule's 1e-12.
_CLEAR_GAP = 1e-9

#: The clear-optimum screen's tensors per structure (:func:`_screen_tensors`), bounded in bytes.
_SCREENS = _Memo(64 << 20)
#: The screen's squared workload terms per node, by structure and what they are computed from
#: (the lag contributions, the history's workload, ``τ_w`` and ``λ_w``): they do not depend on the
#: engagement, and decisions of many states share a workload history (:func:`_screen_workload`).
_SCREEN_WORKLOADS = _Memo(4 << 20)


def forget() -> None:
    """Empty this module's memories of compiled problems (results never depend on them)."""
    for memo in (_STRUCTURES, _COEFFICIENTS, _COEFFICIENT_STEPS, _SCREENS, _SCREEN_WORKLOADS, _IMPACT_PRODUCTS,
                 _LAG_PRODUCTS):
        memo.clear()


class _Screen(NamedTuple):
    """The clear-optimum screen's tensors of one structure (:func:`_screen_tensors`), on the
    tree of the feasible sequences' prefixes: the engagement and the workload at prediction step
    ``l`` depend on the actions up to ``l`` alone, so they are computed once per *node* (a
    feasible prefix of length ``l + 1``; 363 nodes for the 243 sequences of 3 actions over 5
    steps, against 1,215 (sequence, step) pairs) and each sequence's cost sums its ``L`` nodes'.

    With ``V`` nodes, ``C`` used columns of ``K ⊗ (a^e)`` (``e = 0..E−1``) and ``A`` actions:"""

    seqs: np.ndarray         # (N, L) the feasible sequences, lexicographic
    chain: np.ndarray        # (L, N) sequence n's node at step l
    m: np.ndarray            # (V, 2·C + L) [P | Q | onehot(l)]: P, Q as integer polynomials in the decay
    s: np.ndarray            # (V, L·A + L) [S | onehot(l)]: S of :func:`_compiled` per node
    columns: np.ndarray      # (C,) which of the A·E columns of K ⊗ (a^e) the C columns of P and Q are
    factor_index: np.ndarray  # (2·C + L,) each column's factor in [K, −K, g_{t_k}] (length 2·A + 1)
    exponent: np.ndarray     # (2·C + L,) each column's power of the decay before the age τ (Q's and
    #                          onehot(l)'s columns, from C on, are multiplied by a^τ too)


def _screen_tensors(n_actions: int, allowed_bytes: bytes, horizon: int) -> _Screen:
    """The screen's tensors (:class:`_Screen`): the engagement coefficients ``P`` and ``Q`` of
    :func:`_compiled` as polynomials in the step decay ``a``, per node ``v`` of the prefix tree,
    ``P[v, k] = Σ_e M[v, k·E + e]·a^e`` (``Q`` in the rows from ``V`` on; only the columns some
    node uses are kept, the no-query action's never are). The integer counts come from running
    the recurrence of :func:`_engagement_coefficients` on polynomials (a factor ``a^m`` shifts
    the exponents by ``m``), so one product with ``K ⊗ (a^e)`` gives ``P·K`` and ``Q·K`` for any
    decay: nothing is recomputed when an estimator's decay changes at every decision.
    Read-only, remembered (:data:`_SCREENS`)."""
    structure = (n_actions, allowed_bytes, horizon)
    found = _SCREENS.get(structure)
    if found is not None:
        return found
    known = _STRUCTURES.get(structure)
    seqs, s = known if known is not None else _STRUCTURES.put(structure, _structure(*structure))
    n = seqs.shape[0]
    # exponents stay below 2L + 1: a gap and the decay after it are each at most L − 1 steps
    e_max = 2 * horizon + 1
    cp = np.zeros((n, n_actions, e_max), dtype=np.int64)
    cq = np.zeros((n, n_actions, e_max), dtype=np.int64)
    m_p = np.zeros((n, horizon, n_actions, e_max), dtype=np.int64)
    m_q = np.zeros((n, horizon, n_actions, e_max), dtype=np.int64)
    rows = np.arange(n)
    exponents = np.arange(e_max)

    def shifted(c: np.ndarray, by: np.ndarray) -> np.ndarray:  # c·a^by, per sequence
        out = np.zeros_like(c)
        src = exponents[None, :] - by[:, None]  # out[n, :, e] = c[n, :, e − by[n]]
        ok = src >= 0
        nn, ee = np.nonzero(ok)
        out[nn, :, ee] = c[nn, :, src[nn, ee]]
        return out

    for l, (steps, queried, onehot, seen, first) in enumerate(_coefficient_steps(seqs, n_actions)):
        new_cp = shifted(cp, steps)
        new_cq = shifted(cq, steps)
        hot = onehot.astype(np.int64)
        new_cp[:, :, 0] += hot  # K, and −a^gap·K after an earlier query
        later = seen & queried[:, 0]
        new_cp[rows[later], :, steps[later]] -= hot[later]
        firsts = first[:, 0]
        new_cq[rows[firsts], :, steps[firsts]] += hot[firsts]  # the first query's a^l·K
        m_p[:, l] = new_cp
        m_q[:, l] = new_cq
        cp = np.where(queried[:, :, None], new_cp, cp)
        cq = np.where(queried[:, :, None], new_cq, cq)
    used = np.nonzero(m_p.any(axis=(0, 1, 2)) | m_q.any(axis=(0, 1, 2)))[0]
    e = max(horizon, int(used.max(initial=0)) + 1)
    # the prefix tree: a node per distinct prefix seqs[:, :l + 1], numbered level by level
    chain = np.empty((n, horizon), dtype=np.intp)
    firsts, levels, offset, code = [], [], 0, np.zeros(n, dtype=np.int64)
    for l in range(horizon):
        code = code * n_actions + seqs[:, l]
        _, first_row, inverse = np.unique(code, return_index=True, return_inverse=True)
        chain[:, l] = offset + inverse.ravel()
        firsts.append(first_row)
        levels.append(np.full(first_row.size, l, dtype=np.intp))
        offset += first_row.size
    node_rows = np.concatenate(firsts)
    level = np.concatenate(levels)
    m_p = m_p[node_rows, level, :, :e].reshape(offset, -1)
    m_q = m_q[node_rows, level, :, :e].reshape(offset, -1)
    columns = np.nonzero(m_p.any(axis=0) | m_q.any(axis=0))[0]
    onehot = level[:, None] == np.arange(horizon)[None, :]
    action, power = np.divmod(columns, e)
    return _SCREENS.put(structure, _Screen(
        seqs=seqs, chain=np.ascontiguousarray(chain.T),
        m=np.hstack((m_p[:, columns], m_q[:, columns], onehot)).astype(float),
        s=np.hstack((s[node_rows, level], onehot)).astype(float), columns=columns,
        factor_index=np.concatenate((action, n_actions + action, np.full(horizon, 2 * n_actions))),
        exponent=np.concatenate((power, power, np.arange(horizon))).astype(float)))


def _clear_optimum(problem: MPCProblem, structure: tuple) -> Solution | None:
    """The optimum of a compiled problem when it is clear, else ``None``.

    The costs are those of :func:`_compiled_cost` by other operations, so they can differ from
    them by rounding: per node of the prefix tree (:func:`_screen_tensors`), ``√w_e·(g − g_des)``
    in one product of ``[P | Q | onehot(l)]`` with ``√w_e·[K ⊗ a^e, −a^τ·K ⊗ a^e,
    a^{τ+l}·g_{t_k} − g_des]`` and ``√λ_w·(w − τ_w)`` in one of ``[S | onehot(l)]`` with
    ``√λ_w·[C, hist_w − τ_w]``; the positive part of the second, both squared, and each
    sequence's cost the sum of its nodes'. The sequence is returned only when every other
    feasible sequence costs more by a relative :data:`_CLEAR_GAP` (far beyond that rounding),
    so that :func:`_compiled_cost` and its tie rule would choose the same one; otherwise (a tie
    or a near-tie) the caller decides by :func:`_compiled_cost`. The returned cost is this
    computation's (equal to the reference's within rounding). Without ``expected_loads`` only.
    ``structure``: ``(A, allowed bytes, L)``."""
    screen = _screen_tensors(*structure)
    horizon, c = problem.horizon, screen.columns.size
    a, k = problem.step_decay, problem.impacts
    x = np.concatenate((k, -k, (problem.g_tk,)))[screen.factor_index]
    x *= a**screen.exponent
    x[c:] *= a**problem.age
    x[-horizon:] -= problem.g_des
    if problem.w_engagement != 1.0:
        x *= math.sqrt(problem.w_engagement)
    e = screen.m @ x
    e *= e
    e += _screen_workload(problem, structure, screen)
    cost = np.add.reduce(np.take(e, screen.chain), axis=0)  # each sequence's L nodes
    i = int(cost.argmin())
    best = float(cost[i])
    if np.count_nonzero(cost <= best + _CLEAR_GAP * max(1.0, abs(best))) > 1:
        return None
    return Solution(tuple(screen.seqs[i].tolist()), best, int(problem.n_actions**horizon))


def _screen_workload(problem: MPCProblem, structure: tuple, screen: _Screen) -> np.ndarray:
    """``(√λ_w·(w − τ_w))₊²`` per node of the screen (:func:`_clear_optimum`), shape (V,),
    read-only: ``[S | onehot(l)]`` times ``√λ_w·[C, hist_w − τ_w]``, its positive part squared;
    remembered by what it is computed from (:data:`_SCREEN_WORKLOADS`), so that the same
    operations give it once for every decision with the same workload history."""
    lag, history = problem.lag_contributions(), problem.history_workload()
    key = (structure, lag.tobytes(), history.tobytes(), float(problem.tau_w), float(problem.lambda_w))
    found = _SCREEN_WORKLOADS.get(key)
    if found is not None:
        return found[0]
    y = np.concatenate((lag.ravel(), history - problem.tau_w))
    if problem.lambda_w != 1.0:
        y *= math.sqrt(problem.lambda_w)
    w = screen.s @ y
    np.maximum(w, 0.0, out=w)
    w *= w
    return _SCREEN_WORKLOADS.put(key, (w,))[0]


def _products(compiled: tuple | None, p: np.ndarray, q: np.ndarray, s: np.ndarray, impacts: np.ndarray,
              lag: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``P·K``, ``Q·K`` and ``S·C`` of :func:`_compiled_cost`: they depend on the compiled
    tensors (named by ``compiled``, the arguments of :func:`_compiled`) and on the impacts and
    the lag contributions alone, not on the decision's state, so they are computed once (by the
    same operations, hence the same numbers) for every state that shares them."""
    if compiled is None:
        return p @ impacts, q @ impacts, s @ lag.ravel()
    key_k = (compiled, impacts.tobytes())
    pk_qk = _IMPACT_PRODUCTS.get(key_k)
    if pk_qk is None:
        pk_qk = (p @ impacts, q @ impacts)
        _remember(_IMPACT_PRODUCTS, key_k, pk_qk)
    key_c = (compiled[:3], lag.tobytes(), lag.shape)  # S is the same for every step_decay
    sc = _LAG_PRODUCTS.get(key_c)
    if sc is None:
        sc = s @ lag.ravel()
        _remember(_LAG_PRODUCTS, key_c, sc)
    return pk_qk[0], pk_qk[1], sc


def _remember(memo: OrderedDict, key: tuple, value) -> None:
    for arr in (value if isinstance(value, tuple) else (value,)):
        arr.setflags(write=False)
    memo[key] = value
    if len(memo) > _PRODUCTS_SIZE:
        memo.popitem(last=False)


def _compiled_cost(problem: MPCProblem, p: np.ndarray, q: np.ndarray, s: np.ndarray,
                   seqs: np.ndarray | None = None, compiled: tuple | None = None) -> np.ndarray:
    """Costs of every compiled sequence, shape (N,); equal to ``evaluate(problem, seqs).cost``.
    ``compiled`` (the arguments ``p``, ``q``, ``s`` came from) lets the state-free products be
    reused (:func:`_products`)."""
    horizon = problem.horizon
    a = problem.step_decay
    a_tau = a**problem.age
    decay = a_tau * a ** np.arange(horizon)
    pk, qk, sc = _products(compiled, p, q, s, problem.impacts, problem.lag_contributions())
    g = decay[None, :] * problem.g_tk + pk - a_tau * qk
    w = problem.history_workload()[None, :] + sc
    if problem.expected_loads is not None:  # the retry-aware prediction's expected forced queries
        retry = problem.retry_contributions()
        for m in range(horizon):
            w[:, m:] += retry[m][: horizon - m, seqs[:, m]].T
    return (problem.w_engagement * (problem.g_des - g) ** 2).sum(axis=1) + (
        problem.lambda_w * np.maximum(0.0, w - problem.tau_w) ** 2).sum(axis=1)
