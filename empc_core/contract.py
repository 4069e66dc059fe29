"""What a domain plugin hands the session, checked at the boundary.

A plugin's mistake (a confidence of NaN or 1.4, ``execute`` returning nothing, a float image)
is reported where it happens, naming the domain, the plugin that registered it, the method and
what was wrong, instead of surfacing later as a bare ``NaN`` in the log or a traceback deep in
the controller. Each check costs a type test and a comparison.
"""

from __future__ import annotations

import math
from numbers import Real
from typing import Any

import numpy as np

from .domain import Attempt, AttemptResult, Domain, InteractionType, QueryRequest, TaskPlan
from .errors import ConfigError, PluginContractError

__all__ = ["domain_label", "check_confidence", "check_prediction", "check_plan", "check_attempt", "check_request",
           "check_result", "check_truth", "check_floor", "forceable_unassisted", "check_assistance",
           "check_content", "check_revision"]


def _number(value: Any) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool)


def _fraction(value: Any) -> bool:
    if type(value) is float:  # the common case, without the abstract-class test (NaN fails both comparisons)
        return 0.0 <= value <= 1.0
    return _number(value) and math.isfinite(float(value)) and 0.0 <= float(value) <= 1.0


def check_confidence(value: Any, who: str) -> float:
    """``C(φ, o)`` as a float, or :class:`PluginContractError`."""
    if not _fraction(value):
        raise PluginContractError(f"{who}: confidence_model.confidence returned {value!r}; "
                                  "it must be a finite number in [0, 1] (1: sure to succeed)")
    return float(value)


def check_prediction(value: Any, who: str, step: int) -> float | None:
    """A predicted confidence: None (no prediction) or a finite number in [0, 1]."""
    if value is not None and not _fraction(value):
        raise PluginContractError(f"{who}: confidence_model.predict returned {value!r} for step {step}; "
                                  "it must be None (no prediction) or a finite number in [0, 1]")
    return None if value is None else float(value)


def _returns(value: Any, cls: type, who: str, method: str, shape: str = "") -> Any:
    """``value`` when it is a ``cls``; else the error naming ``method`` and what it must return."""
    if not isinstance(value, cls):
        raise PluginContractError(f"{who}: {method} returned {type(value).__name__}; it must return "
                                  f"{'an' if cls.__name__[0] in 'AEIOU' else 'a'} {cls.__name__}{shape}")
    return value


def domain_label(domain: Any) -> str:
    """How errors name ``domain``: ``domain 'NAME'`` (its class's name when it has none)."""
    return f"domain {getattr(domain, 'name', type(domain).__name__)!r}"


def check_plan(plan: Any, who: str) -> TaskPlan:
    return _returns(plan, TaskPlan, who, "task_plan")


def check_attempt(attempt: Any, who: str) -> Attempt:
    return _returns(attempt, Attempt, who, "prepare_attempt")


def _image(image: Any, who: str, field: str) -> None:
    if image is None:
        return
    ok = isinstance(image, np.ndarray) and image.dtype == np.uint8 and (
        image.ndim == 2 or (image.ndim == 3 and image.shape[2] in (3, 4))) and min(image.shape[:2]) > 0
    if not ok:
        what = (f"an array of dtype {image.dtype} and shape {image.shape}" if isinstance(image, np.ndarray)
                else type(image).__name__)
        raise PluginContractError(f"{who}: query_request's {field} is {what}; it must be a uint8 array "
                                  "(H, W, 3) RGB, 0-255 (convert with (image * 255).astype(np.uint8))")


def check_request(request: Any, query: InteractionType, who: str) -> QueryRequest:
    """The request for ``query``: a QueryRequest, its pictures uint8 (H, W, 3), options for a choice."""
    if not isinstance(request, QueryRequest):
        raise PluginContractError(f"{who}: query_request returned {type(request).__name__} for query "
                                  f"{query.name!r}; it must return a QueryRequest")
    _image(request.image, who, "image")
    _image(request.context_image, who, "context_image")
    if request.check is not None and not callable(request.check):
        raise PluginContractError(f"{who}: query_request's check for {query.name!r} must be a function of the "
                                  f"answer's value returning a reason or None, got {type(request.check).__name__}")
    if query.form == "choice" and request.options is not None and not all(
            isinstance(o, str) for o in request.options):
        raise PluginContractError(f"{who}: query_request's options for {query.name!r} must be strings, "
                                  f"got {request.options!r}")
    fields = request.fields
    if query.form == "points" and fields and ("candidates" in fields or "directions" in fields
                                                     or "angle_prompt" in fields):
        from .pictures.aids import aid_problem

        image = request.image
        size = (640, 480) if image is None else (int(image.shape[1]), int(image.shape[0]))  # the blank canvas
        problem = aid_problem(fields, size)
        if problem:
            raise PluginContractError(f"{who}: query_request for {query.name!r}: {problem}")
    return request


def check_result(result: Any, who: str) -> AttemptResult:
    _returns(result, AttemptResult, who, "execute", "(success, used_answer, reason, info), also when the attempt failed")
    if result.stopped and result.success:
        raise PluginContractError(f"{who}: execute returned a result both stopped and successful; a stopped "
                                  "attempt is neither (AttemptResult.stopped_motion(outcome))")
    return result


def check_truth(request: QueryRequest, who: str) -> None:
    """A simulated user picks a choice or a yes/no from ``truth``: such a query without one
    cannot be simulated. (A drawing may come without one: the simulated user then answers
    ``None``, "a drawing was given", for domains that only need to know that it was.)"""
    kind = request.query.form
    if request.truth is None and (kind == "yes_no" or (kind == "choice" and request.options)):
        raise PluginContractError(
            f"{who}: query_request gave no truth for query {request.query.name!r}; the simulated user answers "
            "from QueryRequest.truth (the correct option, a bool, or {'points': [[x, y], ...]})")


def check_floor(value: Any, who: str, skill: str) -> float | None:
    """A declared confidence floor: None (no promise) or a finite number in [0, 1]."""
    if value is not None and not _fraction(value):
        raise PluginContractError(f"{who}: confidence_model.floor returned {value!r} for skill {skill!r}; "
                                  "it must be None (no promise) or a finite number in [0, 1]")
    return None if value is None else float(value)


def forceable_unassisted(domain: Domain, tau_c: float, who: str) -> dict[str, float | None]:
    """The skills of ``domain``'s library that the task-success constraint (eq. 6) can force (no
    floor, or a floor ``≤ τ_c``) and that no query of its query set is task-assistive for, each
    with its floor, in the library's order."""
    found: dict[str, float | None] = {}
    floor = getattr(domain.confidence_model, "floor", None)
    for skill in domain.skills.names:
        if domain.queries.task_assistive(skill):
            continue
        value = check_floor(floor(skill), who, skill) if floor is not None else None
        if value is None or value <= tau_c:
            found[skill] = value
    return found


def _query_set(domain: Domain) -> str:
    """The query set in words: what each query assists, for a message."""
    parts = [f"{q.name} assists {sorted(q.assists)}" for q in domain.queries if q.assists]
    fake = [q.name for q in domain.queries if not q.assists]
    if fake:
        parts.append(f"{', '.join(fake)} engagement-only")
    return "; ".join(parts)


def check_assistance(domain: Domain, tau_c: float, source: str, who: str) -> None:
    """Refuse, at config load, a domain with a skill that can be forced and has no task-assistive
    query (:class:`ConfigError` naming ``source``, the domain and plugin ``who``, the skills, ``τ_c``
    and the two ways out)."""
    found = forceable_unassisted(domain, tau_c, who)
    if not found:
        return
    names = ", ".join(repr(s) for s in found)
    floors = ", ".join(f"floor({s!r}) = {f}" for s, f in found.items())
    many = len(found) > 1
    raise ConfigError(
        f"{source}: {who}: no query is task-assistive for skill{'s' if many else ''} {names}, yet the "
        f"task-success constraint can force one: an attempt whose confidence is <= task.tau_c = {tau_c} "
        f"with the retries used up must ask a query that assists its skill, and the confidence model "
        f"promises no floor above {tau_c} ({floors}). Add a query whose assists include {names} "
        f"(the query set: {_query_set(domain)}), or, if the "
        f"confidence of {names} never falls to {tau_c} or below, declare that floor with "
        f"ConfidenceModel.floor (docs/plugin-api.md)")


def check_content(domain: Domain, source: str, who: str) -> None:
    """Refuse, at config load, an interaction type the domain gives no content for (content is
    given per type's name, never by form: a type declared in a config with no content of its
    own would otherwise be shown another's)."""
    gives = getattr(domain, "gives_content", None)
    if gives is None:
        return
    missing = [q.name for q in domain.queries if gives(q.name) is False]
    if missing:
        raise ConfigError(
            f"{source}: {who}: the domain gives no content for interaction type{'s' if len(missing) > 1 else ''} "
            f"{', '.join(repr(m) for m in missing)}; it gives content for {domain.content_names()}. Remove "
            f"{'them' if len(missing) > 1 else 'it'} from the domain's queries, or give the content in a plugin "
            "(a method marked @content(name), docs/plugin-api.md)")


def check_revision(revision: Any, interaction: Any, remaining: Any, skills: Any, who: str) -> Any:
    """A plan revision from ``Domain.on_answer``: None, or a PlanRevision of the steps from the
    current one on (the same count and indices; the current step's skill and target kept;
    every skill in the library), from an interaction whose effect may change the task."""
    from .interactions import PlanRevision

    if revision is None:
        return None
    where = f"{who}: on_answer for {interaction.name!r}"
    if not isinstance(revision, PlanRevision):
        raise PluginContractError(f"{where} returned {type(revision).__name__}; it must return a PlanRevision or None")
    if not interaction.changes_task:
        raise PluginContractError(f"{where} revised the plan, but the interaction's effect is {interaction.effect!r}; "
                                  "only an effect 'plan' or 'parameter' may (declare it so, or return None)")
    steps = tuple(revision.steps)
    want = [s.index for s in remaining]
    if [getattr(s, "index", None) for s in steps] != want:
        raise PluginContractError(f"{where}: the revision's steps have indices {[getattr(s, 'index', None) for s in steps]}; "
                                  f"they must be the remaining steps' {want} (the plan keeps its T steps)")
    first, now = steps[0], remaining[0]
    if (first.skill, first.target) != (now.skill, now.target):
        raise PluginContractError(f"{where}: the current step {now.index} is under way ({now.skill} {now.target!r}); "
                                  f"the revision made it {first.skill} {first.target!r} (only its info may change)")
    for s in steps:
        skills.get(s.skill)
    return revision
