"""The monitor's text: the status line and the last decision explained, as Markdown."""

from __future__ import annotations

from typing import Any

from .. import tables
from .state import MonitorState

__all__ = ["status_markdown", "decision_markdown", "metrics_markdown"]


def _num(value: Any, digits: int = 3) -> str:
    return "–" if value is None else f"{float(value):.{digits}f}"


def status_markdown(state: MonitorState, mode: str = "running") -> str:
    """Step, attempt, skill, confidence, retries and the latest query, answer and outcome;
    ``mode`` says what the run is doing until it has finished."""
    if not state.events:
        return "**Waiting for the session to start…**"
    if state.finished:
        run = "finished"
    elif mode.startswith("**stopped**"):  # the live run's own words: its reason and what Continue does
        run = mode
    elif state.stopped_by:  # (a replay, or a frame before the live control is read): the logged stop and its reason
        run = f"**stopped** by the {state.stopped_by}" + (f": {state.stop_reason}" if state.stop_reason else "")
    else:
        run = mode
    lines = [
        f"**Step {state.t} / {state.steps}** · attempt {state.attempt + 1} · {run}",
        "",
        f"skill `{state.skill or '–'}`" + (f" on `{state.target}`" if state.target else "")
        + f" · confidence {_num(state.confidence, 2)} · retries used {state.retries_used}",
        "",
        f"g_t {_num(state.engagement)} (g_des {_num(state.g_des, 2)}) · "
        f"w_t {_num(state.workload)} (τ_w {_num(state.tau_w, 2)})",
    ]
    if state.last_query:
        answer = state.last_answer
        if answer is None or not _answers(answer, state):
            said = "waiting for the answer"
        elif not answer.get("answered"):
            said = "no answer"
        else:
            said = f"answered by {answer.get('source', '?')}"
        lines += ["", f"last query `{state.last_query}`: {said}"]
    if state.outcome:
        t, attempt = state.outcome_at
        lines += ["", f"last attempt (step {t}, attempt {attempt + 1}): {state.outcome}"]
    upcoming = state.upcoming()
    if upcoming:
        lines += ["", "next: " + ", ".join(f"`{x}`" for x in upcoming)]
    if state.revisions:
        last = state.revisions[-1]
        lines += ["", f"plan revised at step {last.get('t')} by `{last.get('query')}`: {last.get('reason') or 'no reason given'}"]
    return "\n".join(lines)


def _answers(answer: dict[str, Any], state: MonitorState) -> bool:
    """Whether ``answer`` is the answer to the latest query: by its ``query_id`` (logs written
    before query ids existed fall back to the query's type)."""
    if state.last_query_id is not None or answer.get("query_id") is not None:
        return answer.get("query_id") == state.last_query_id
    return answer.get("query") == state.last_query


def decision_markdown(event: dict[str, Any] | None) -> str:
    """The last ``decision`` event: the chosen query, whether the task-success constraint
    forced it, and for E-MPC the planned sequence with predicted ``g``, ``w`` and cost terms."""
    if event is None:
        return "No decision yet."
    query = event.get("query")
    lines = [
        f"**{'ask `' + query + '`' if query else 'no query'}** at step {event['t']}, attempt {event['attempt'] + 1}",
        "",
        ("**forced** by the task-success constraint: confidence ≤ τ_c with no retries left, "
         "so a task-assistive query was required" if event.get("forced") else "not forced"),
        "",
        f"confidence {_num(event.get('confidence'), 2)} · g now {_num(event.get('engagement_before'))} · "
        f"w now {_num(event.get('workload_before'))} · g_des {_num(event.get('g_des'), 2)} · "
        f"τ_w {_num(event.get('tau_w'), 2)}",
    ]
    explanation = event.get("explanation")
    if not explanation or "planned" not in explanation:
        lines += ["", "This policy gives no plan to explain."]
        return "\n".join(lines)
    planned = explanation["planned"]
    g = explanation.get("predicted_engagement", [])
    w = explanation.get("predicted_workload", [])
    eg = explanation.get("engagement_cost", [])
    wc = explanation.get("workload_cost", [])
    lines += ["", *tables.table(["l", "action", "g", "w", "(g_des − g)²", "λ_w·max(0, w − τ_w)²"],
                                ([i, action or "–", *(_num(seq[i]) if i < len(seq) else "–" for seq in (g, w, eg, wc))]
                                 for i, action in enumerate(planned)))]
    lines += ["", f"total cost **{_num(explanation.get('cost'), 4)}** = Σ engagement "
              f"{_num(sum(eg), 4)} + Σ workload {_num(sum(wc), 4)}"]
    return "\n".join(lines)


def metrics_markdown(metrics: dict[str, float] | None) -> str:
    """The four metrics at the end of a run (fractions in [0, 1])."""
    if not metrics:
        return ""
    from ..metrics import METRIC_LABELS

    rows = [(METRIC_LABELS.get(k, k), f"{float(v):.3f}") for k, v in metrics.items() if isinstance(v, (int, float))]
    return "\n".join(tables.table(["metric", "value"], rows))
