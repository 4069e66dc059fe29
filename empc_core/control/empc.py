"""The E-MPC policy (paper eq. 5–7) and its ablations as flags on the same controller."""

from __future__ import annotations

import itertools
from collections import OrderedDict
from collections.abc import Sequence

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ..domain import InteractionType
from ..errors import InfeasibleProblemError
from . import solve
from .policy import Decision, DecisionState, Policy
from .problem import MPCProblem, evaluate

__all__ = ["EMPCOptions", "EMPC"]


class EMPCOptions(BaseModel):
    """Options of E-MPC; the paper's values are the defaults of ``empc_core/defaults/policies.yaml``."""

    model_config = ConfigDict(extra="forbid")

    horizon: int = Field(ge=1, le=12, description="prediction horizon L [steps], cut at the task end")
    lambda_w: float = Field(ge=0, description="weight λ_w of the workload penalty")
    engagement_cost: bool = Field(True, description="false: the NoEngagementTrack ablation")
    workload_cost: bool = Field(True, description="false: the NoWorkloadCst ablation")
    fake_queries: bool = Field(True, description="false: the NoFakeQueries ablation: only task-assistive queries "
                                                 "(those that assist a skill)")
    transparent: bool = Field(
        False, description="true: transparent E-MPC: every interaction but the engagement-only ('fake') questions, "
                           "those that ask something and change nothing (an explanation, a choice that changes "
                           "the plan stay); with the paper's query set the same as fake_queries: false")
    retries_in_prediction: bool = Field(
        False, description="true: the prediction expects the forced queries of retries (docs/model.md); "
                           "false: the paper's one-attempt prediction")
    retry_prior_mean: float = Field(0.1, ge=0, le=1, description="prior P(a step of a skill needs a forced query)")
    retry_prior_low_mean: float = Field(
        0.5, ge=0, le=1, description="prior P(a forced query | the step's first attempt had confidence <= tau_c)")
    retry_prior_weight: float = Field(2.0, gt=0, description="weight of either prior, in steps of the skill")
    cache_size: int = Field(200_000, ge=0, description="optimal sequences remembered per process (exact: keyed by the whole problem); 0 disables")


#: Solutions shared by every E-MPC instance of the process, keyed by the options that shape the
#: problem and by everything the problem is built from (so a hit is exactly the same problem).
_SOLUTIONS: OrderedDict[tuple, tuple[int, ...]] = OrderedDict()
#: (the options' signature, the query set's contents) -> a number that stands for them in the
#: keys of ``_SOLUTIONS``. Numbers are never reused: when the table is emptied (at 4096 pairs,
#: e.g. an estimator's impacts changing at every decision), a pair met again gets a new one and
#: its old entries are merely never hit.
_PREFIXES: dict[tuple, int] = {}
_PREFIX_NUMBERS = itertools.count()


#: One object per distinct workload history (its bytes), per distinct set of feasible-action
#: rows and per distinct optimal sequence in the keys and values of ``_SOLUTIONS``: equal ones
#: are shared, not held once per entry (the study's 200,000 entries repeat a few ten thousand
#: histories, a few hundred row sets and at most A^L sequences). Each table is emptied at
#: 65,536 objects (later entries then merely share less).
_HISTORY_BYTES: dict[bytes, bytes] = {}
_ROWS: dict[tuple, tuple] = {}
_SEQUENCES: dict[tuple[int, ...], tuple[int, ...]] = {}


def forget() -> None:
    """Empty the solutions memory, the tables its keys share and the feasible-action rows per
    query set (results never depend on them: a query set met again gets a new number, never an
    old one, and an instance keeps the rows it holds)."""
    for table in (_SOLUTIONS, _HISTORY_BYTES, _ROWS, _SEQUENCES, _PREFIXES, _ROW_TABLES):
        table.clear()


def _shared(table: dict, value):
    found = table.get(value)
    if found is None:
        if len(table) >= 1 << 16:
            table.clear()
        found = table[value] = value
    return found


#: The feasible-action rows of a query set under the options (``_prefix`` number -> ({(skill,
#: forced): row}, {later skills: rows})): the same for every instance with that number, so the
#: study's conditions share them.
_ROW_TABLES: dict[int, tuple[dict, dict]] = {}


def _row_tables(number: int) -> tuple[dict, dict]:
    tables = _ROW_TABLES.get(number)
    if tables is None:
        if len(_ROW_TABLES) >= 4096:
            _ROW_TABLES.clear()
        tables = _ROW_TABLES[number] = ({}, {})
    return tables


def _prefix(content: tuple) -> int:
    number = _PREFIXES.get(content)
    if number is None:
        if len(_PREFIXES) >= 4096:
            _PREFIXES.clear()
        number = _PREFIXES[content] = next(_PREFIX_NUMBERS)
    return number


class EMPC(Policy):
    """Engagement-aware MPC: asks the first action of the exact optimum of eq. 7."""

    name = "EMPC"

    def __init__(self, options: EMPCOptions):
        self.options = options
        o = options
        self._signature = (o.horizon, o.lambda_w, o.engagement_cost, o.workload_cost, o.fake_queries,
                           o.transparent, o.retries_in_prediction, o.retry_prior_mean, o.retry_prior_low_mean,
                           o.retry_prior_weight)
        # what depends on the query set alone, for the last query set seen (a run's is fixed)
        self._for_queries: object = None
        self._actions: list[InteractionType | None] = []
        self._queries_key = -1
        self._arrays: tuple[np.ndarray, np.ndarray] | None = None
        self._rows: dict[tuple[str, bool], tuple[bool, ...]] = {}
        self._later_rows: dict[tuple[str, ...], tuple[tuple[bool, ...], ...]] = {}

    @property
    def targets_read(self) -> frozenset[str]:
        """``g_des`` with the engagement cost, ``τ_w`` with the workload cost: an ablation that
        drops a cost term decides the same for every value of its target."""
        return frozenset(({"g_des"} if self.options.engagement_cost else set())
                         | ({"tau_w"} if self.options.workload_cost else set()))

    def _targets(self, state: DecisionState) -> tuple[float, float]:
        """``(g_des, τ_w)`` of the problem: a target whose cost term is off (weight 0) enters as
        0.0, so that its value is never read and the cost is the same (0 · anything finite)."""
        o = self.options
        return (state.g_des if o.engagement_cost else 0.0), (state.tau_w if o.workload_cost else 0.0)

    def actions(self, state: DecisionState) -> list[InteractionType | None]:
        """The action set ``Q' ∪ {0}``: the no-query action, then the query types this variant
        may ask: all of ``Q``; with ``fake_queries: false`` (NoFakeQueries) only the
        task-assistive ones (``q.assists`` not empty); with ``transparent: true`` all but the
        engagement-only questions (``q.engagement_only``). The two differ only where a domain
        offers an interaction that assists no skill and is not engagement-only (a choice that
        reorders the plan, an explanation): transparent E-MPC may ask it, NoFakeQueries never."""
        o = self.options
        return [None] + [q for q in state.queries
                         if (o.fake_queries or q.assists) and not (o.transparent and q.engagement_only)]

    def _of_queries(self, state: DecisionState) -> None:
        """Remember what :meth:`actions`, the key and :meth:`problem` read of ``state.queries``
        (a query set, like its query types, does not change; a list is read anew every time)."""
        queries = state.queries
        if queries is self._for_queries and not isinstance(queries, list):
            return
        self._actions = self.actions(state)
        # the options and the query set as one small number: equal contents, equal numbers
        content = (self._signature, tuple((q.name, q.q_d, q.q_rd, q.impact, q.assists, q.engagement_only)
                                          for q in queries))
        self._queries_key = _prefix(content)
        self._arrays = None
        self._rows, self._later_rows = _row_tables(self._queries_key)
        self._for_queries = queries

    def expected_retry_loads(self, state: DecisionState, allowed: np.ndarray) -> np.ndarray | None:
        """``E[q]`` of the forced queries the retries will ask, per prediction step, shape (L, 2)
        (``None`` with the paper's one-attempt prediction).

        At step ``t + l`` of skill ``φ`` the task-success constraint asks ``φ``'s cheapest
        task-assistive query ``q_φ`` when the retries run out on a low confidence; its
        probability is this run's frequency for ``φ`` with a prior (``p̂ = (k + m·p_0)/(n + m)``,
        :attr:`DecisionState.retry_counts`): at ``l = 0``, before a retry remains and with
        confidence ``≤ τ_c``, the frequency among steps whose first attempt was low
        (``retry_prior_low_mean``); at ``l ≥ 1`` among all steps of ``φ`` (``retry_prior_mean``).
        Nothing is expected where the step is forced already, where no query assists ``φ``, or
        at ``l = 0`` with a confident attempt or no retry left; and nothing where the plan asks
        a task-assistive query for ``φ`` itself (``MPCProblem.retry_exempt``)."""
        o = self.options
        if not o.retries_in_prediction:
            return None
        length = allowed.shape[0]
        out = np.zeros((length, 2))
        w0 = state.workload.kernel[0]
        m = o.retry_prior_weight
        for l in range(length):
            skill = state.skills[state.t - 1 + l]
            assist = state.queries.task_assistive(skill)
            if not assist or not allowed[l, 0]:
                continue
            n, k, n_low, k_low = state.retry_counts.get(skill, (0, 0, 0, 0))
            if l == 0:
                if state.attempt >= state.tau_r or state.confidence > state.tau_c:
                    continue
                p = (k_low + m * o.retry_prior_low_mean) / (n_low + m)
            else:
                p = (k + m * o.retry_prior_mean) / (n + m)
            q = min(assist, key=lambda x: float(w0 @ x.vector))
            out[l] = p * q.vector
        return out

    def _allowed_rows(self, state: DecisionState, length: int) -> Sequence[tuple[bool, ...]]:
        """The feasible actions of each of the ``length`` prediction steps (eq. 6 per step: a
        forced step allows only its skill's task-assistive queries), one row of
        :meth:`actions` each; remembered per (skill, forced). ``_of_queries`` must have run."""
        t = state.t
        window = None
        if state.tau_r != 0:
            # retries left at every later step: none of them is forced, so the rows after the
            # first are a function of the skills that follow (remembered by them)
            skills = state.skills
            window = tuple(skills[t: t - 1 + length])
            first = self._rows.get((skills[t - 1], state.forced))
            rest = self._later_rows.get(window)
            if first is not None and rest is not None:
                return (first, *rest)
        rows = self._rows_by_step(state, length)
        if window is not None:
            if len(self._later_rows) >= 4096:
                self._later_rows.clear()
            self._later_rows[window] = tuple(rows[1:])
        return rows

    def _rows_by_step(self, state: DecisionState, length: int) -> list[tuple[bool, ...]]:
        """:meth:`_allowed_rows` step by step."""
        t, tau_c = state.t, state.tau_c
        actions = self._actions
        predicted = state.predicted_confidence
        retries_left = state.tau_r != 0
        rows = []
        for l in range(length):
            skill = state.skills[t - 1 + l]
            if l == 0:
                c, forced = state.confidence, state.forced
            else:
                c = predicted[l - 1] if l - 1 < len(predicted) else None
                forced = c is not None and c <= tau_c and not retries_left
            row = self._rows.get((skill, forced))
            if row is None:
                # an interaction that assists no skill (engagement-only or transparent) fits any
                # step that is not forced; a task-assistive one the steps of its skills
                row = (not forced,) + tuple(q.is_task_assistive(skill) or (not forced and q.unforced)
                                            for q in actions[1:])
                if not any(row):
                    # the backstop of the check at config load (docs/plugin-api.md, ConfidenceModel.floor)
                    raise InfeasibleProblemError(
                        f"step {t + l}: skill {skill!r} needs a task-assistive query but the query set "
                        f"has none for it ({[q.name for q in state.queries]}): its "
                        f"{'confidence' if l == 0 else 'predicted confidence'} {c} is <= tau_c = {tau_c} "
                        f"with the retries used up; a domain whose confidence model declares a floor above "
                        f"tau_c for {skill!r} (ConfidenceModel.floor) must never give it less"
                    )
                self._rows[(skill, forced)] = row
            rows.append(row)
        return rows

    def problem(self, state: DecisionState) -> tuple[MPCProblem, list[InteractionType | None]]:
        """The optimisation of eq. 7 at this decision, with the constraint of eq. 6 per step."""
        self._of_queries(state)
        actions = self._actions
        length = min(self.options.horizon, state.T - state.t + 1)
        rows = self._allowed_rows(state, length)
        allowed = np.array(rows, dtype=bool)
        if self._arrays is None:  # (read-only once a problem holds them)
            self._arrays = (np.array([[0.0, 0.0]] + [q.vector for q in actions[1:]]),
                            np.array([0.0] + [q.impact for q in actions[1:]]))
        loads, impacts = self._arrays
        g_des, tau_w = self._targets(state)
        problem = MPCProblem(
            loads=loads,
            impacts=impacts,
            allowed=allowed,
            g_tk=state.engagement.g_tk,
            age=state.t - state.engagement.t_k,
            step_decay=state.step_decay,
            kernel=state.workload.kernel,
            bias=state.workload.bias,
            history=state.history,
            g_des=g_des,
            tau_w=tau_w,
            w_engagement=1.0 if self.options.engagement_cost else 0.0,
            lambda_w=self.options.lambda_w if self.options.workload_cost else 0.0,
            expected_loads=self.expected_retry_loads(state, allowed),
            retry_exempt=np.array([[q is not None and q.is_task_assistive(state.skills[state.t - 1 + l]) for q in actions]
                                   for l in range(length)]) if self.options.retries_in_prediction else None,
        )
        return problem, list(actions)

    def _key(self, state: DecisionState) -> tuple:
        """Everything :meth:`problem` reads, so equal keys mean equal problems."""
        o = self.options
        t = state.t
        length = min(o.horizon, state.T - t + 1)
        self._of_queries(state)
        workload = state.workload
        kernel = getattr(workload, "_kernel_bytes", None)
        engagement = state.engagement
        history = _shared(_HISTORY_BYTES, state.history.tobytes())
        problem = (engagement.g_tk, t - engagement.t_k, state.step_decay, history,
                   workload.kernel.tobytes() if kernel is None else kernel, workload.bias, *self._targets(state))
        if not o.retries_in_prediction:
            # the skills and predicted confidences enter the problem only through the feasible
            # actions of each step (their rows): steps of different skills with the same rows
            # make the same problem
            return self._queries_key, _shared(_ROWS, tuple(self._allowed_rows(state, length))), *problem
        window = state.skills[t - 1: t - 1 + length]
        return (
            self._queries_key, tuple(window), tuple(state.predicted_confidence[: length - 1]),
            state.forced, state.tau_c, state.tau_r, *problem, state.attempt, state.confidence,
            tuple(sorted((s, c) for s, c in state.retry_counts.items() if s in window)),
        )

    def decide(self, state: DecisionState) -> Decision:
        key = self._key(state) if self.options.cache_size else None
        sequence = _SOLUTIONS.get(key) if key is not None else None
        if sequence is not None:
            _SOLUTIONS.move_to_end(key)
        problem = actions = None
        if sequence is None:
            problem, actions = self.problem(state)
            sequence = solve(problem).sequence
            if key is not None:
                _SOLUTIONS[key] = sequence = _shared(_SEQUENCES, sequence)
                if len(_SOLUTIONS) > self.options.cache_size:
                    _SOLUTIONS.popitem(last=False)
        if not state.explain:  # (the key or the problem has read this state's query set)
            return Decision(self._actions[sequence[0]], forced=state.forced)
        if problem is None:
            problem, actions = self.problem(state)
        return Decision(actions[sequence[0]], forced=state.forced, explanation=self.explain(problem, actions, sequence))

    @staticmethod
    def explain(problem: MPCProblem, actions: list[InteractionType | None], sequence: tuple[int, ...]) -> dict:
        """The planned sequence with its predicted ``g``, ``w`` and each cost term per step."""
        ev = evaluate(problem, np.array([sequence]))
        return {
            "planned": [None if actions[a] is None else actions[a].name for a in sequence],
            "cost": float(ev.cost[0]),
            "engagement_cost": ev.engagement_cost[0].tolist(),
            "workload_cost": ev.workload_cost[0].tolist(),
            "predicted_engagement": ev.engagement[0].tolist(),
            "predicted_workload": ev.workload[0].tolist(),
            **({} if problem.expected_loads is None else
               {"expected_retry_loads": problem.expected_loads.tolist()}),
        }
