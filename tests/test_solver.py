"""The exact E-MPC optimisation (paper eq. 5–7, paper-notes §4) against a brute force."""

import itertools
import math

import numpy as np
import pytest

from empc_core.control import MPCProblem, branch_and_bound, enumerate_solve, evaluate, solve
from empc_core.control import enumeration
from empc_core.control import solver as solver_module
from empc_core.errors import ConfigError, InfeasibleProblemError

A = math.exp(-0.5)
SOLVERS = {"branch_and_bound": branch_and_bound, "enumerate_solve": enumerate_solve, "solve": solve}


# ---------------------------------------------------------------- the reference, in plain Python


def sequence_cost(p: MPCProblem, seq) -> float:
    """The paper's cost of one action sequence, written out step by step with Python floats."""
    loads = p.loads.tolist()
    impacts = p.impacts.tolist()
    kernel = p.kernel.tolist()
    history = p.history.tolist()
    g_tk, age = float(p.g_tk), int(p.age)
    total = 0.0
    for l, act in enumerate(seq):
        # eq. 1
        a = p.step_decay**age
        if act != 0:
            g = a * g_tk + (1.0 - a) * impacts[act]
            g_tk, age = g, 1
        else:
            g = a * g_tk
            age += 1
        # eq. 3 at task step t + l: lag j looks at step t + l − j
        w = float(p.bias)
        for j, (wd, wrd) in enumerate(kernel):
            i = l - j
            if i > 0:
                qd, qrd = loads[seq[i]]
            elif i == 0:
                qd = loads[seq[0]][0] + history[0][0]
                qrd = loads[seq[0]][1] + history[0][1]
            else:
                qd, qrd = history[-i]
            w += wd * qd + wrd * qrd
        total += p.w_engagement * (p.g_des - g) ** 2 + p.lambda_w * max(0.0, w - p.tau_w) ** 2
    return total


def brute_force(p: MPCProblem) -> dict[tuple, float]:
    """Cost of every feasible sequence."""
    allowed = p.allowed.tolist()
    out = {}
    for seq in itertools.product(range(p.n_actions), repeat=p.horizon):
        if all(allowed[l][a] for l, a in enumerate(seq)):
            out[seq] = sequence_cost(p, seq)
    return out


def random_problem(rng: np.random.Generator, n_actions=None, horizon=None) -> MPCProblem:
    n_a = int(rng.integers(2, 5)) if n_actions is None else n_actions
    n_l = int(rng.integers(1, 7)) if horizon is None else horizon
    loads = np.vstack([[0.0, 0.0], rng.choice([0.5, 1.0, 2.0, 3.0], size=(n_a - 1, 2))])
    if rng.random() < 0.5:
        loads[1:] = rng.uniform(0.0, 3.0, (n_a - 1, 2))
    impacts = np.r_[0.0, rng.uniform(0.0, 1.0, n_a - 1)]
    allowed = np.ones((n_l, n_a), dtype=bool)
    for l in range(n_l):
        if rng.random() < 0.3:  # a forced step: only some queries
            allowed[l, 0] = False
            subset = rng.random(n_a - 1) < 0.5
            subset[rng.integers(n_a - 1)] = True
            allowed[l, 1:] = subset
        elif rng.random() < 0.2:  # some query types infeasible here
            allowed[l, 1:] = rng.random(n_a - 1) < 0.5
    h = int(rng.integers(1, 9))
    if rng.random() < 0.5:
        kernel = np.full((h, 2), float(rng.choice([0.025, rng.uniform(0.0, 0.2)])))
    else:
        kernel = rng.uniform(0.0, 0.15, (h, 2))
    history = rng.choice([0.0, 1.0, 2.0, 3.0], size=(h, 2)) * (rng.random((h, 1)) < 0.5)
    variant = rng.integers(4)
    return MPCProblem(
        loads=loads,
        impacts=impacts,
        allowed=allowed,
        g_tk=float(rng.uniform(0, 1)),
        age=int(rng.integers(0, 5)),
        step_decay=A if rng.random() < 0.5 else float(rng.uniform(0.2, 1.0)),
        kernel=kernel,
        bias=float(rng.uniform(0.0, 0.3)) if rng.random() < 0.5 else 0.0,
        history=history,
        g_des=float(rng.uniform(0, 1)),
        tau_w=float(rng.uniform(0, 1)),
        w_engagement=0.0 if variant == 1 else 1.0,
        lambda_w=0.0 if variant == 2 else (float(rng.uniform(1, 200)) if variant == 3 else 100.0),
    )


def check_optimal(problem: MPCProblem, solution, costs: dict) -> None:
    best = min(costs.values())
    tol = 1e-9 * max(1.0, abs(best))
    assert solution.sequence in costs, "the solution must be feasible"
    assert len(solution.sequence) == problem.horizon
    assert solution.cost == pytest.approx(best, abs=tol)
    assert costs[solution.sequence] == pytest.approx(best, abs=tol)
    # when the first action of the optimum is unique by a clear margin, it is the one chosen
    firsts = {}
    for seq, c in costs.items():
        firsts[seq[0]] = min(firsts.get(seq[0], math.inf), c)
    ranked = sorted(firsts.items(), key=lambda kv: kv[1])
    if len(ranked) == 1 or ranked[1][1] > ranked[0][1] + 1e-7:
        assert solution.first == ranked[0][0]


# ---------------------------------------------------------------- against the brute force


@pytest.mark.slow
@pytest.mark.parametrize("solver", SOLVERS)
def test_optimal_on_random_instances(solver):
    rng = np.random.default_rng(20240611)
    fn = SOLVERS[solver]
    for _ in range(320):
        problem = random_problem(rng)
        check_optimal(problem, fn(problem), brute_force(problem))


def test_evaluate_matches_the_plain_cost():
    rng = np.random.default_rng(5)
    for _ in range(100):
        problem = random_problem(rng)
        costs = brute_force(problem)
        seqs = np.array(list(costs))
        ev = evaluate(problem, seqs)
        np.testing.assert_allclose(ev.cost, list(costs.values()), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(ev.cost, ev.engagement_cost.sum(axis=1) + ev.workload_cost.sum(axis=1))


def test_enumeration_in_chunks(monkeypatch):
    # force the chunked path (no compiled tensors, tiny chunks) so chunk results are merged
    monkeypatch.setattr(enumeration, "_SMALL", 0)
    monkeypatch.setattr(enumeration, "_CHUNK", 7)
    rng = np.random.default_rng(11)
    for _ in range(60):
        problem = random_problem(rng)
        check_optimal(problem, enumeration.enumerate_solve(problem), brute_force(problem))


@pytest.mark.slow
@pytest.mark.parametrize("solver", SOLVERS)
def test_larger_instances(solver):
    # A^L > 4096: enumeration chunks, solve() dispatches to branch and bound
    rng = np.random.default_rng(99)
    for _ in range(3):
        problem = random_problem(rng, n_actions=5, horizon=6)
        check_optimal(problem, SOLVERS[solver](problem), brute_force(problem))


# ---------------------------------------------------------------- hand-made problems


def problem_kwargs(loads, impacts, allowed, memory: int = 10, **kw) -> dict:
    """An ``MPCProblem``'s arguments: the actions' ``loads`` (n_a, 2) and ``impacts`` (n_a,), the
    ``allowed`` actions per step (L, n_a), g_{t_k} = 0.1 one step old, decay ``A``, a kernel of
    0.025 over ``memory`` steps with no load yet, g_des = τ_w = 0.5; ``kw`` over them."""
    base = dict(
        loads=np.array(loads, dtype=float),
        impacts=np.array(impacts, dtype=float),
        allowed=np.array(allowed, dtype=bool),
        g_tk=0.1,
        age=1,
        step_decay=A,
        kernel=np.full((memory, 2), 0.025),
        bias=0.0,
        history=np.zeros((memory, 2)),
        g_des=0.5,
        tau_w=0.5,
    )
    return base | kw


# ---------------------------------------------------------------- ties


def tie_problem(allowed, loads=((0, 0), (1, 1), (2, 2)), impacts=(0.0, 0.5, 1.0), **kw) -> MPCProblem:
    return MPCProblem(**(problem_kwargs(loads, impacts, allowed, tau_w=1.0, w_engagement=0.0) | kw))


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("horizon", [1, 3, 5])
def test_ties_go_to_no_query_first(solver, horizon):
    # w_engagement = 0 and τ_w = 1 (never reached): every sequence costs 0
    problem = tie_problem(np.ones((horizon, 3)))
    sol = SOLVERS[solver](problem)
    assert sol.cost == 0.0
    assert sol.first == 0
    # λ_w = 0 as well: still a tie, still no query
    sol = SOLVERS[solver](tie_problem(np.ones((horizon, 3)), lambda_w=0.0, tau_w=0.0))
    assert sol.first == 0


@pytest.mark.parametrize("solver", SOLVERS)
def test_forced_tie_goes_to_the_query_adding_least_workload(solver):
    # first step forced: both queries tie (cost 0), the easy one adds 0.05 < 0.10
    allowed = [[False, True, True], [True, True, True]]
    sol = SOLVERS[solver](tie_problem(allowed, loads=((0, 0), (2, 2), (1, 1)), impacts=(0.0, 1.0, 0.5)))
    assert sol.first == 2
    assert sol.sequence[1] == 0


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("horizon", [1, 3, 7])
def test_identical_query_types_tie_to_the_lower_index(solver, horizon):
    # actions 1 and 2 are the same query: every optimum has a twin; the lower index wins
    problem = tie_problem(np.ones((horizon, 3)), loads=((0, 0), (1, 1), (1, 1)), impacts=(0.0, 0.7, 0.7),
                          w_engagement=1.0, g_des=0.9)
    sol = SOLVERS[solver](problem)
    assert 2 not in sol.sequence
    assert sol.first == 1


# ---------------------------------------------------------------- a hand-worked instance


def hand_problem(tau_w: float) -> MPCProblem:
    return MPCProblem(**problem_kwargs([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]], [0.0, 0.5, 1.0], np.ones((1, 3)),
                                       g_des=0.8, tau_w=tau_w))


@pytest.mark.parametrize("solver", SOLVERS)
def test_single_step_by_hand(solver):
    # a = e^{−0.5} = 0.6065306597, g_tk = 0.1, age 1, g_des = 0.8
    # no query:  g = 0.1·a                          = 0.0606530660, cost = 0.7393469² = 0.5466339
    # easy:      g = 0.0606530660 + 0.3934693403·0.5 = 0.2573877361, cost = 0.5426123² = 0.2944281
    # hard:      g = 0.0606530660 + 0.3934693403     = 0.4541224063, cost = 0.3458776² = 0.1196313
    # w = 0.05 (easy) or 0.10 (hard), both below τ_w = 0.5: no workload cost
    g = {0: 0.1 * A, 1: 0.1 * A + (1 - A) * 0.5, 2: 0.1 * A + (1 - A) * 1.0}
    assert g[0] == pytest.approx(0.0606530660, abs=1e-10)
    assert g[1] == pytest.approx(0.2573877361, abs=1e-10)
    assert g[2] == pytest.approx(0.4541224063, abs=1e-10)
    cost = {a: (0.8 - g[a]) ** 2 for a in g}
    assert cost[0] == pytest.approx(0.5466339, abs=1e-7)
    assert cost[1] == pytest.approx(0.2944281, abs=1e-7)
    assert cost[2] == pytest.approx(0.1196313, abs=1e-7)
    sol = SOLVERS[solver](hand_problem(tau_w=0.5))
    assert sol.sequence == (2,)
    assert sol.cost == pytest.approx(cost[2], abs=1e-12)

    # τ_w = 0.06: the hard query costs 100·(0.10 − 0.06)² = 0.16 more → 0.2796313,
    # the easy one nothing (0.05 ≤ 0.06) → 0.2944281; the hard query still wins
    sol = SOLVERS[solver](hand_problem(tau_w=0.06))
    assert sol.sequence == (2,)
    assert sol.cost == pytest.approx(cost[2] + 0.16, abs=1e-12)

    # τ_w = 0.03: hard costs 100·0.07² = 0.49 more → 0.6096313, easy 100·0.02² = 0.04 more →
    # 0.3344281, no query 0.5466339: the easy query wins
    sol = SOLVERS[solver](hand_problem(tau_w=0.03))
    assert sol.sequence == (1,)
    assert sol.cost == pytest.approx(cost[1] + 0.04, abs=1e-12)

    # τ_w = 0: hard +1.0 → 1.1196313, easy +0.25 → 0.5444281 < 0.5466339: easy still (just) wins
    sol = SOLVERS[solver](hand_problem(tau_w=0.0))
    assert sol.sequence == (1,)
    assert sol.cost == pytest.approx(cost[1] + 0.25, abs=1e-12)


# ---------------------------------------------------------------- errors


def valid_kwargs(**kw) -> dict:
    return problem_kwargs([[0.0, 0.0], [1.0, 1.0]], [0.0, 0.5], np.ones((2, 2)), memory=3) | kw


def test_infeasible_problem_raises():
    allowed = np.array([[True, True], [False, False], [True, False]])
    with pytest.raises(InfeasibleProblemError, match="prediction step 1"):
        MPCProblem(**valid_kwargs(allowed=allowed))


def test_infeasible_is_not_a_config_error():
    assert not issubclass(InfeasibleProblemError, ConfigError)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"loads": np.array([[1.0, 0.0], [1.0, 1.0]])}, "row 0 = \\[0, 0\\]"),
        ({"loads": np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])}, "loads must have shape \\(A, 2\\)"),
        ({"loads": np.array([[0.0, 0.0], [-1.0, 1.0]])}, "must be ≥ 0"),
        ({"impacts": np.array([0.0, 1.5])}, "impacts must have shape \\(2,\\) with values in \\[0, 1\\]"),
        ({"impacts": np.array([0.0, 0.5, 0.5])}, "impacts must have shape \\(2,\\)"),
        ({"allowed": np.ones((2, 3), dtype=bool)}, "allowed must have shape \\(L, 2\\)"),
        ({"allowed": np.ones((0, 2), dtype=bool)}, "allowed must have shape"),
        ({"kernel": np.full((3, 2), -0.1)}, "kernel must have shape \\(H, 2\\) with weights ≥ 0"),
        ({"history": np.zeros((4, 2))}, "history must have the kernel's shape \\(3, 2\\)"),
        ({"g_tk": 1.2}, "g_tk and g_des must lie in \\[0, 1\\]"),
        ({"g_des": -0.1}, "g_tk and g_des must lie in \\[0, 1\\]"),
        ({"age": -1}, "age must be ≥ 0"),
        ({"step_decay": 0.0}, "step_decay in \\(0, 1\\]"),
        ({"step_decay": 1.5}, "step_decay in \\(0, 1\\]"),
    ],
)
def test_problem_validation(kw, match):
    with pytest.raises(ConfigError, match=match):
        MPCProblem(**valid_kwargs(**kw))


@pytest.mark.parametrize("kw", [{"lambda_w": -100.0}, {"w_engagement": -1.0}])
def test_negative_cost_weights_are_rejected(kw):
    with pytest.raises(ConfigError):
        MPCProblem(**valid_kwargs(**kw))


def test_problem_arrays_are_read_only():
    p = MPCProblem(**valid_kwargs())
    for arr in (p.loads, p.impacts, p.allowed, p.kernel, p.history):
        with pytest.raises(ValueError):
            arr.flat[0] = 1


# ---------------------------------------------------------------- pruning at work


def paper_like_problem(rng: np.random.Generator, horizon: int) -> MPCProblem:
    """The feeding queries (easy [1, 1] K 0.5, hard [2, 2] K 1), the default kernel, a random
    history, engagement state and targets, and some forced steps."""
    allowed = np.ones((horizon, 3), dtype=bool)
    forced = rng.random(horizon) < 0.2
    allowed[forced, 0] = allowed[forced, 1] = False
    history = rng.choice([0.0, 1.0, 2.0], size=(10, 1)) * np.ones((1, 2)) * (rng.random((10, 1)) < 0.4)
    return MPCProblem(loads=np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]), impacts=np.array([0.0, 0.5, 1.0]),
                      allowed=allowed, g_tk=float(rng.uniform()), age=int(rng.integers(0, 4)), step_decay=A,
                      kernel=np.full((10, 2), 0.025), bias=0.0, history=history, g_des=float(rng.uniform()),
                      tau_w=float(rng.choice([0.25, 0.5, 0.75])))


@pytest.mark.slow
def test_branch_and_bound_prunes_and_stays_exact_on_problems_big_enough_to_prune():
    # 4^8 = 65536, 5^7 = 78125 and 3^10 = 59049 sequences: enumeration evaluates every one
    rng = np.random.default_rng(20250107)
    bounded = dominated = 0
    for i in range(90):
        if i % 4 == 3:
            problem = paper_like_problem(rng, 10)
        else:
            n_a, n_l = [(4, 8), (5, 7), (3, 10)][i % 4]
            problem = random_problem(rng, n_actions=n_a, horizon=n_l)
        sol, ref = branch_and_bound(problem), enumerate_solve(problem)
        tol = 1e-9 * max(1.0, abs(ref.cost))
        assert sol.cost == pytest.approx(ref.cost, abs=tol), i
        assert evaluate(problem, np.array([sol.sequence])).cost[0] == pytest.approx(ref.cost, abs=tol)
        assert problem.allowed[np.arange(problem.horizon), list(sol.sequence)].all()
        assert sol.bounded + sol.dominated <= sol.nodes < problem.n_actions**problem.horizon
        bounded += sol.bounded
        dominated += sol.dominated
    # both rules fired, often: the optimum above survived them
    assert bounded > 1000 and dominated > 100


@pytest.mark.slow
def test_dominance_fires_on_the_paper_sized_problem():
    rng = np.random.default_rng(3)
    fired = 0
    for _ in range(30):
        problem = paper_like_problem(rng, 10)
        sol = branch_and_bound(problem)
        assert sol.cost == pytest.approx(enumerate_solve(problem).cost, abs=1e-9 * max(1.0, sol.cost))
        fired += sol.dominated > 0
    assert fired >= 5


def test_enumeration_reports_no_pruning():
    problem = random_problem(np.random.default_rng(1), n_actions=3, horizon=4)
    sol = enumerate_solve(problem)
    assert (sol.bounded, sol.dominated, sol.nodes) == (0, 0, 81)


@pytest.mark.parametrize("solver", SOLVERS)
def test_the_dominance_margin_is_needed_in_full(solver):
    # Two first actions with the same last-query step and no future workload (H = 1): action 1
    # (impact 0, no load) keeps g = 0; action 2 (K = 0.2, load [1, 1]) gives g_s = 0.02·0.9^s
    # but pays 100·(2·0.0215)² = 0.1849 of workload now. g_des = 1; later steps cannot ask.
    #   action 1: Σ_{s<6} 1² = 6
    #   action 2: Σ (1 − 0.02·0.9^s)² + 0.1849 = 6 − 0.04·4.68559 + 0.0004·3.776684 + 0.1849
    #           = 5.9989871, the optimum by 0.001.
    # After step 0 action 2 costs 0.1849 − (1 − 0.98²) = 0.1453 more, while the margin is
    # M·Δg = 2·1·Σ_{s=1..5} 0.9^s·0.02 = 0.1474: a margin 1.5 % smaller prunes the optimum.
    allowed = np.zeros((6, 3), dtype=bool)
    allowed[0] = [False, True, True]
    allowed[1:, 0] = True
    problem = MPCProblem(loads=np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0]]), impacts=np.array([0.0, 0.0, 0.2]),
                         allowed=allowed, g_tk=0.0, age=1, step_decay=0.9, kernel=np.array([[0.0215, 0.0215]]),
                         bias=0.0, history=np.zeros((1, 2)), g_des=1.0, tau_w=0.0)
    sol = SOLVERS[solver](problem)
    assert sol.sequence == (2, 0, 0, 0, 0, 0)
    assert sol.cost == pytest.approx(6 - 0.04 * 4.68559 + 0.0004 * 3.7766842 + 0.1849, abs=1e-6)


def test_all_sequences_are_every_action_sequence_in_lexicographic_order():
    problem = MPCProblem(**valid_kwargs(allowed=np.ones((3, 2), dtype=bool)))
    seqs = enumeration.all_sequences(problem)
    assert seqs.tolist() == [list(s) for s in itertools.product(range(2), repeat=3)]
    assert seqs.dtype == np.intp
    assert enumeration.all_sequences(problem, 3, 6).tolist() == seqs[3:6].tolist()
    assert enumeration.all_sequences(problem, stop=2).tolist() == seqs[:2].tolist()


def test_the_search_counts_by_hand_on_a_one_step_problem():
    # one step, three feasible actions: three nodes, and the last level is never pruned
    problem = hand_problem(tau_w=0.5)
    sol = branch_and_bound(problem)
    assert (sol.nodes, sol.bounded, sol.dominated) == (3, 0, 0)
    # two of the three actions feasible
    allowed = np.array([[False, True, True]])
    sol = branch_and_bound(MPCProblem(**{**valid_kwargs(), "loads": np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]),
                                         "impacts": np.array([0.0, 0.5, 1.0]), "allowed": allowed}))
    assert (sol.nodes, sol.bounded, sol.dominated) == (2, 0, 0)


@pytest.mark.parametrize("solver", SOLVERS)
def test_steps_where_no_query_is_allowed_yet(solver):
    # the bound's engagement interval has no upper end until a query can be asked
    rng = np.random.default_rng(8)
    for _ in range(20):
        problem = random_problem(rng, n_actions=3, horizon=7)
        allowed = problem.allowed.copy()
        allowed[:2] = [True, False, False]
        problem = MPCProblem(**{f: getattr(problem, f) for f in (
            "loads", "impacts", "g_tk", "age", "step_decay", "kernel", "bias", "history", "g_des", "tau_w",
            "w_engagement", "lambda_w")}, allowed=allowed)
        check_optimal(problem, SOLVERS[solver](problem), brute_force(problem))


def test_enumeration_compiles_problems_of_at_most_4096_sequences(monkeypatch):
    calls = []
    for name in ("_compiled", "_screen_tensors"):
        real = getattr(enumeration, name)

        def spy(*args, real=real):
            calls.append(args)
            return real(*args)

        monkeypatch.setattr(enumeration, name, spy)
    rng = np.random.default_rng(4)
    exactly = random_problem(rng, n_actions=4, horizon=6)  # 4^6 = 4096
    above = random_problem(rng, n_actions=5, horizon=6)    # 5^6 = 15625
    for problem, compiled in ((exactly, 1), (above, 0)):
        calls.clear()
        sol = enumeration.enumerate_solve(problem)
        assert bool(calls) == bool(compiled)
        calls.clear()
        assert enumeration.enumerate_solve(problem, compile_small=False).sequence == sol.sequence
        assert calls == []  # compile_small=False never compiles


def test_derived_arrays_are_computed_once_and_read_only():
    p = MPCProblem(**valid_kwargs())
    for method in (p.lag_contributions, p.history_workload):
        first = method()
        assert method() is first
        with pytest.raises(ValueError):
            first.flat[0] = 1.0


def test_evaluate_accepts_sequences_as_any_integral_array():
    p = MPCProblem(**valid_kwargs())
    as_int = evaluate(p, np.array([[0, 1], [1, 1]])).cost
    np.testing.assert_array_equal(evaluate(p, np.array([[0.0, 1.0], [1.0, 1.0]])).cost, as_int)
    np.testing.assert_array_equal(evaluate(p, [[0, 1], [1, 1]]).cost, as_int)


def test_chunked_enumeration_reports_every_sequence_as_a_node(monkeypatch):
    monkeypatch.setattr(enumeration, "_SMALL", 0)
    problem = random_problem(np.random.default_rng(2), n_actions=3, horizon=4)
    assert enumeration.enumerate_solve(problem).nodes == 81


@pytest.mark.parametrize("solver", SOLVERS)
def test_a_tie_of_exactly_two_goes_to_the_query_adding_least_workload(solver):
    # one forced step, two queries, every cost 0: the easy one (listed second) adds less
    sol = SOLVERS[solver](tie_problem([[False, True, True]], loads=((0, 0), (2, 2), (1, 1)), impacts=(0.0, 1.0, 0.5)))
    assert sol.sequence == (2,)


# ---------------------------------------------------------------- the compiled enumeration's clear optimum


def _reference_choice(problem):
    """The compiled enumeration's own costs and tie rule, without the fused screen."""
    compiled = (problem.n_actions, problem.allowed.tobytes(), problem.horizon, problem.step_decay)
    seqs, p, q, s = enumeration._compiled(*compiled)
    costs = enumeration._compiled_cost(problem, p, q, s, seqs, compiled)
    i = enumeration.select_best(problem, seqs, costs)
    return tuple(seqs[i].tolist()), float(costs[i]), compiled[:3]


def test_the_fused_screen_chooses_what_the_compiled_costs_choose_or_leaves_it_to_them():
    rng = np.random.default_rng(21)
    screened = 0
    for _ in range(400):
        problem = random_problem(rng)
        if problem.n_actions**problem.horizon > 4096:
            continue
        sequence, cost, compiled = _reference_choice(problem)
        clear = enumeration._clear_optimum(problem, compiled)
        if clear is not None:
            screened += 1
            assert clear.sequence == sequence
            assert clear.cost == pytest.approx(cost, rel=1e-12, abs=1e-13)
        sol = enumeration.enumerate_solve(problem)
        assert sol.sequence == sequence and sol.cost == pytest.approx(cost, rel=1e-12, abs=1e-13)
    assert screened > 200  # most optima are clear


def _screen_case(n_actions, horizon):
    allowed = np.ones((horizon, n_actions), dtype=bool)
    allowed[0, 0] = False  # a forced first step
    if horizon > 2:
        allowed[2, 1:] = False  # a step where only "no query" is allowed
    return allowed, enumeration._screen_tensors(n_actions, allowed.tobytes(), horizon)


@pytest.mark.parametrize("n_actions, horizon", [(3, 1), (3, 5), (2, 12), (4, 6), (5, 3)])
def test_the_screens_polynomials_are_the_engagement_coefficients(n_actions, horizon):
    # P and Q of the recurrence (eq. 1 on coefficients) at every (sequence, step), read back
    # from the screen's integer exponent counts at that sequence's node at several decays, with
    # some steps forced and some never querying
    rng = np.random.default_rng(n_actions * 100 + horizon)
    _, screen = _screen_case(n_actions, horizon)
    seqs, c = screen.seqs, screen.columns.size
    nodes = screen.m.shape[0]
    m = screen.m
    assert np.array_equal(m, np.round(m)) and screen.exponent.max() <= 2 * horizon
    action, power = screen.factor_index[:c], screen.exponent[:c]
    assert np.array_equal(action, screen.factor_index[c:2 * c] - n_actions)  # Q's columns: −K's
    assert np.all(action > 0)  # the no-query action's impact never enters
    for a in (1.0, 0.97, 0.5, float(rng.uniform(0.01, 1.0))):
        p, q = enumeration._engagement_coefficients(seqs, n_actions, a)
        for part, reference in ((m[:, :c], p), (m[:, c:2 * c], q)):
            poly = np.zeros((nodes, n_actions))
            np.add.at(poly.T, action, (part * a ** power).T)  # Σ_e M[v, k·E + e]·a^e per action k
            np.testing.assert_allclose(poly[screen.chain.T], reference, rtol=0, atol=1e-12)


@pytest.mark.parametrize("n_actions, horizon", [(3, 1), (3, 5), (2, 12), (4, 6), (5, 3)])
def test_the_screens_tree_holds_every_prefix_once(n_actions, horizon):
    # a node per distinct feasible prefix, numbered level by level; each sequence's chain runs
    # through the nodes of its own prefixes; S and the step's one-hot per node are the
    # (sequence, step) ones
    allowed, screen = _screen_case(n_actions, horizon)
    seqs, chain = screen.seqs, screen.chain
    nodes = screen.m.shape[0]
    prefixes = {tuple(seqs[n, :l + 1]) for n in range(seqs.shape[0]) for l in range(horizon)}
    assert nodes == len(prefixes) == int(sum(np.prod(allowed.sum(axis=1)[:l + 1]) for l in range(horizon)))
    node_of = {}
    for n in range(seqs.shape[0]):
        for l in range(horizon):
            assert node_of.setdefault(chain[l, n], tuple(seqs[n, :l + 1])) == tuple(seqs[n, :l + 1])
    levels = np.argmax(screen.m[:, -horizon:], axis=1)
    assert np.array_equal(screen.m[:, -horizon:].sum(axis=1), np.ones(nodes))
    assert np.all(np.diff(levels) >= 0) and all(levels[v] == len(node_of[v]) - 1 for v in node_of)
    _, s = enumeration._structure(n_actions, allowed.tobytes(), horizon)
    assert np.array_equal(screen.s[:, -horizon:], screen.m[:, -horizon:])
    for l in range(horizon):
        np.testing.assert_array_equal(screen.s[chain[l], :-horizon], s[:, l])


@pytest.mark.parametrize("horizon", [1, 3, 5])
def test_ties_and_near_ties_are_left_to_the_tie_rule(horizon):
    # every sequence costs 0: a tie the screen must not decide
    problem = tie_problem(np.ones((horizon, 3)))
    _, _, compiled = _reference_choice(problem)
    assert enumeration._clear_optimum(problem, compiled) is None
    # twin query types: each optimum has a twin of the same cost
    twins = tie_problem(np.ones((horizon, 3)), loads=((0, 0), (1, 1), (1, 1)), impacts=(0.0, 0.7, 0.7),
                        w_engagement=1.0, g_des=0.9)
    _, _, compiled = _reference_choice(twins)
    assert enumeration._clear_optimum(twins, compiled) is None
    # a twin whose impact is larger by 1e-13: closer than the screen's gap, so the reference decides
    near = tie_problem(np.ones((horizon, 3)), loads=((0, 0), (1, 1), (1, 1)), impacts=(0.0, 0.7, 0.7 + 1e-13),
                       w_engagement=1.0, g_des=0.9)
    sequence, _, compiled = _reference_choice(near)
    assert enumeration._clear_optimum(near, compiled) is None
    assert enumeration.enumerate_solve(near).sequence == sequence


def test_a_clear_optimum_is_the_brute_force_one():
    rng = np.random.default_rng(5)
    for _ in range(60):
        problem = random_problem(rng, horizon=int(rng.integers(1, 5)))
        _, _, compiled = _reference_choice(problem)
        clear = enumeration._clear_optimum(problem, compiled)
        if clear is None:
            continue
        costs = brute_force(problem)
        best = min(costs.values())
        assert costs[clear.sequence] == pytest.approx(best, rel=1e-12, abs=1e-13)
        assert all(c > best + 1e-10 for seq, c in costs.items() if seq != clear.sequence)


# ---------------------------------------------------------------- branch and bound's parts


def test_the_row_groups_are_uniques_partition():
    rng = np.random.default_rng(8)
    for shape in ((1, 1), (40, 1), (200, 3), (500, 6)):
        key = rng.integers(0, 3, size=shape).astype(float) * 1e9  # many equal rows, as rounded workloads
        key[rng.random(shape) < 0.05] = -0.0  # −0.0 and 0.0 are the same value
        labels = solver_module._row_groups(key)
        _, inverse = np.unique(key, axis=0, return_inverse=True)
        inverse = inverse.ravel()
        same = labels[:, None] == labels[None, :]
        assert np.array_equal(same, inverse[:, None] == inverse[None, :])


def test_the_greedy_upper_bound_is_the_cost_of_the_sequence_it_completes():
    # branch and bound's upper bound is the sum of the greedy tail's stage costs: it must be the
    # cost evaluate gives that whole sequence (with and without retry-aware expected loads)
    rng = np.random.default_rng(9)
    for i in range(60):
        p = random_problem(rng)
        if i % 3 == 0:
            p = MPCProblem(**{f: getattr(p, f) for f in (
                "loads", "impacts", "allowed", "g_tk", "age", "step_decay", "kernel", "bias", "history", "g_des",
                "tau_w", "w_engagement", "lambda_w")}, expected_loads=rng.uniform(0, 0.5, (p.horizon, 2)))
        tails, added = solver_module._greedy_completion(
            p, -1, np.array([p.g_tk]), np.array([-p.age]), np.zeros((1, p.horizon)), p.history_workload(),
            p.lag_contributions(), p.retry_contributions())
        assert tails.shape == (1, p.horizon) and p.allowed[np.arange(p.horizon), tails[0]].all()
        assert added[0] == pytest.approx(float(evaluate(p, tails).cost[0]), rel=1e-12, abs=1e-13)


def test_the_screens_remembered_workload_terms_are_those_computed_afresh():
    # problems that share a workload history but differ in one thing the workload terms are
    # computed from (τ_w, λ_w, the bias, the kernel, the loads, the history) each screen to the
    # very result of an empty memory; a key that missed one of them would hand back another's
    rng = np.random.default_rng(17)
    base = random_problem(rng, n_actions=3, horizon=5)
    fields = {name: getattr(base, name) for name in ("loads", "impacts", "allowed", "g_tk", "age", "step_decay",
                                                       "kernel", "bias", "history", "g_des")}
    fields.update(tau_w=0.3, w_engagement=1.0, lambda_w=100.0)  # (a workload over τ_w: its terms count)
    variants = [{}, {"tau_w": 0.35}, {"lambda_w": 7.0}, {"bias": fields["bias"] + 0.05},
                {"kernel": np.full(base.kernel.shape, 0.15)},
                {"loads": np.vstack([[0.0, 0.0], fields["loads"][1:] + 0.5])},
                {"history": np.full(base.history.shape, 3.0)}, {"g_tk": 0.1, "g_des": 0.9}]
    structure = (base.n_actions, base.allowed.tobytes(), base.horizon)
    fresh = []
    for change in variants:
        enumeration.forget()
        fresh.append(enumeration._clear_optimum(MPCProblem(**{**fields, **change}), structure))
    enumeration.forget()
    for _ in range(2):  # the memory filled by every variant, then read back by each
        for change, alone in zip(variants, fresh):
            shared = enumeration._clear_optimum(MPCProblem(**{**fields, **change}), structure)
            assert (shared is None) == (alone is None), change
            if alone is not None:
                assert shared.sequence == alone.sequence and shared.cost == alone.cost, change
    clear = [s for s in fresh if s is not None]
    assert len(clear) >= 6 and len({s.cost for s in clear}) == len(clear)  # (each a problem of its own)
