"""Interaction types: what the robot can do with the person, by *form* and by *effect*.

The paper models interaction through query actions only (``paper-notes`` §1); an interaction
type generalises a query type ``q = [q_d, q_rd]`` with impact ``K(q)``:

* its **form**, how it is put to the person (:data:`FORMS`): a question with choices
  (``"choice"``), a drawing of points (and an angle) on a picture (``"points"``), a yes/no
  (``"yes_no"``), or an explanation that needs no answer (``"explanation"``);
* its parameters ``q_d`` (workload side), ``q_rd`` (engagement side) and ``K(q) ∈ [0, 1]``,
  exactly as for a query: E-MPC plans over every interaction type with the action set
  ``Q ∪ {0}`` as it does over queries;
* its **effect** (:data:`EFFECTS`), what the answer does:

  - ``"assist"``: it helps the skills in ``assists`` (the paper's *task-assistive* query); the
    answer goes to ``Domain.execute``;
  - ``"plan"``: the person decides something real about the plan (e.g. which item comes next);
    the domain may revise the remaining steps (``Domain.on_answer`` → :class:`PlanRevision`);
  - ``"parameter"``: the person sets a parameter of the task (e.g. the size of the next bite);
    the domain may revise the current step's ``info`` and the steps after it, as for ``"plan"``;
  - ``"none"``: the answer changes nothing. A *question* with no effect is the paper's
    engagement-only ("fake") query (:attr:`InteractionType.engagement_only`); an
    *explanation* with no effect is transparent: it asks nothing.

A domain gives each type's content by the type's name (:func:`content`), never by its form.
The one declaration of the schema that YAML domains, ``empc plan``'s JSON state and the
plugins' options read is :class:`InteractionSpec`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any, Callable, Literal, get_args

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from . import compat
from .errors import ConfigError

__all__ = [
    "FORMS",
    "ANSWERED_FORMS",
    "EFFECTS",
    "TASK_EFFECTS",
    "Form",
    "Effect",
    "InteractionType",
    "InteractionSpec",
    "PlanRevision",
    "content",
    "content_names",
]

Form = Literal["choice", "points", "yes_no", "explanation"]
#: Every form an interaction type may have (the one list the core and the tablet read).
FORMS: tuple[str, ...] = get_args(Form)
#: The forms that ask the person something (all but ``"explanation"``).
ANSWERED_FORMS: tuple[str, ...] = ("choice", "points", "yes_no")

Effect = Literal["assist", "plan", "parameter", "none"]
#: Every effect an interaction type may have.
EFFECTS: tuple[str, ...] = get_args(Effect)
#: The effects whose answer may revise the plan (``Domain.on_answer`` → :class:`PlanRevision`).
TASK_EFFECTS: tuple[str, ...] = ("plan", "parameter")

_UNSET: Any = object()


@dataclass(frozen=True, init=False)
class InteractionType:
    """An interaction type ``q = [q_d, q_rd]`` with impact ``K(q)``, a form and an effect.

    ``InteractionType(name, q_d, q_rd, impact, assists=frozenset(), form="choice", effect=None)``;
    ``effect`` defaults to ``"assist"`` when ``assists`` names skills, else ``"none"``.
    ``QueryType`` (of ``empc_core.domain``) is its former name and ``answer_kind=`` that of
    ``form=``: both still work and warn (:mod:`empc_core.compat`).

    Attributes:
        name: identifier used in configs and logs.
        q_d: difficulty (workload side), ``≥ 0``.
        q_rd: response difficulty (engagement side), ``≥ 0``.
        impact: ``K(q) ∈ [0, 1]``: the engagement that this interaction at every step converges
            to (user-specific; calibrated per persona).
        assists: the skills it is task-assistive for (effect ``"assist"``), else empty.
        form: one of :data:`FORMS`.
        effect: one of :data:`EFFECTS`.
    """

    name: str
    q_d: float
    q_rd: float
    impact: float
    assists: frozenset[str]
    form: str
    effect: str

    def __init__(self, name: str, q_d: float, q_rd: float, impact: float, assists: Any = frozenset(),
                 form: str = _UNSET, effect: str | None = None, *, answer_kind: str = _UNSET) -> None:
        if answer_kind is not _UNSET:
            compat.warn_old("InteractionType(answer_kind=...)")
            if form is not _UNSET and form != answer_kind:
                raise ConfigError(f"interaction type {name!r}: form {form!r} and answer_kind {answer_kind!r} differ")
            form = answer_kind
        form = "choice" if form is _UNSET else form
        assists = frozenset(assists)
        if effect is None:
            effect = "assist" if assists else "none"
        for key, value in (("name", name), ("q_d", q_d), ("q_rd", q_rd), ("impact", impact), ("assists", assists),
                           ("form", form), ("effect", effect)):
            object.__setattr__(self, key, value)
        self._check()

    def _check(self) -> None:
        who = f"interaction type {self.name!r}"
        if self.q_d < 0 or self.q_rd < 0:
            raise ConfigError(f"{who}: q_d and q_rd must be ≥ 0, got [{self.q_d}, {self.q_rd}]")
        if not 0.0 <= self.impact <= 1.0:
            raise ConfigError(f"{who}: impact K(q) must lie in [0, 1], got {self.impact}")
        if self.form not in FORMS:
            raise ConfigError(f"{who}: form {self.form!r} is not one of {list(FORMS)}")
        if self.effect not in EFFECTS:
            raise ConfigError(f"{who}: effect {self.effect!r} is not one of {list(EFFECTS)}")
        if self.effect == "assist" and not self.assists:
            raise ConfigError(f"{who}: effect 'assist' needs the skills it assists (assists: [...])")
        if self.assists and self.effect != "assist":
            raise ConfigError(f"{who}: assists {sorted(self.assists)} but has effect {self.effect!r}; "
                              "an interaction that assists a skill has effect 'assist'")
        if self.form == "explanation" and self.effect != "none":
            raise ConfigError(f"{who}: an explanation asks nothing, so its effect is 'none', not {self.effect!r}")

    @property
    def answer_kind(self) -> str:
        """The old name of :attr:`form` (deprecated: read ``form``)."""
        compat.warn_old("InteractionType.answer_kind")
        return self.form

    @property
    def vector(self) -> np.ndarray:
        """``q = [q_d, q_rd]``, shape (2,)."""
        return np.array([self.q_d, self.q_rd], dtype=float)

    @property
    def asks(self) -> bool:
        """Whether the person is asked something (every form but ``"explanation"``)."""
        return self.form != "explanation"

    @property
    def engagement_only(self) -> bool:
        """True exactly for a question whose answer changes nothing (the paper's "fake" query):
        effect ``"none"`` and a form that asks. An explanation is not engagement-only: it
        asks nothing, so it pretends nothing."""
        return self.effect == "none" and self.asks

    @property
    def transparent(self) -> bool:
        """True for every interaction that is not engagement-only: its answer matters, or it
        asks nothing."""
        return not self.engagement_only

    @property
    def changes_task(self) -> bool:
        """Whether its answer may revise the plan or a parameter of the task (effect ``"plan"``
        or ``"parameter"``)."""
        return self.effect in TASK_EFFECTS

    @property
    def unforced(self) -> bool:
        """Whether it assists no skill: the planner may choose it at any step the task-success
        constraint does not force (as it did every engagement-only query)."""
        return not self.assists

    def is_task_assistive(self, skill: str) -> bool:
        return skill in self.assists


class InteractionSpec(BaseModel):
    """The one declaration of an interaction type's schema in configs (YAML domains, the
    plugins' options, ``empc plan``'s JSON state): ``q_d``, ``q_rd``, ``impact``, ``assists``,
    ``form`` and ``effect``. (``answer_kind``, the former key of ``form``, still works and warns:
    :mod:`empc_core.compat`.)"""

    model_config = ConfigDict(extra="forbid")

    q_d: float = Field(ge=0, description="difficulty (workload side)")
    q_rd: float = Field(ge=0, description="response difficulty (engagement side)")
    impact: float = Field(ge=0, le=1, description="K(q) (a persona's user.impacts may override it)")
    assists: list[str] = Field(default_factory=list,
                               description="skills it is task-assistive for (empty: it assists none)")
    form: Form = Field("choice", description="choice, points, yes_no or explanation")
    effect: Effect | None = Field(None, description="assist, plan, parameter or none (default: assist when "
                                                    "assists names skills, else none)")

    @model_validator(mode="before")
    @classmethod
    def _former_key(cls, data: Any) -> Any:
        return compat.rename_old_keys(data)

    @model_validator(mode="after")
    def _consistent(self) -> "InteractionSpec":
        try:
            self.interaction("-")
        except ConfigError as exc:
            raise ValueError(str(exc).split(": ", 1)[1]) from None
        return self

    def interaction(self, name: str) -> InteractionType:
        """The interaction type this spec declares under ``name``."""
        return InteractionType(name, self.q_d, self.q_rd, self.impact, frozenset(self.assists), self.form, self.effect)

    def check_skills(self, name: str, skills: Any) -> None:
        """Raise ``ValueError`` when ``assists`` names a skill not in ``skills``."""
        known = set(skills)
        bad = sorted(set(self.assists) - known)
        if bad:
            raise ValueError(f"query {name!r} assists unknown skills {bad}; skills are {sorted(known)}")


@dataclass(frozen=True)
class PlanRevision:
    """A domain's revision of the plan after an answer (``Domain.on_answer``).

    ``steps`` (:class:`~empc_core.domain.TaskStep` each, a layer above this module: annotated
    ``Any``) are the steps from the current one (``t``) to the last (``T``), indices ``t..T``:
    the current step keeps its skill and target (its attempt is under way) and may change its
    ``info`` (a parameter of the coming attempt, which ``execute`` reads from
    ``attempt.step.info``); the later steps may be reordered or changed. ``reason`` says why,
    in plain words, for the log and the screens."""

    steps: tuple[Any, ...]
    reason: str = ""
    details: dict[str, Any] = field(default_factory=dict)


_CONTENT_ATTR = "__empc_content_for__"


def content(*names: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """Mark a domain method as the content of the interaction types ``names``:
    ``method(self, interaction: InteractionType, attempt: Attempt) -> QueryRequest``.

    ``Domain.interaction_request`` looks content up by the type's name, so two types of one
    form each show their own."""
    if not names or not all(isinstance(n, str) and n for n in names):
        raise TypeError("content(...) takes the names of the interaction types it gives content for")

    def mark(method: Callable[..., Any]) -> Callable[..., Any]:
        setattr(method, _CONTENT_ATTR, tuple(getattr(method, _CONTENT_ATTR, ())) + names)
        return method

    return mark


@functools.lru_cache(maxsize=None)
def content_names(cls: type) -> dict[str, str]:
    """``{interaction type name: method name}`` of the :func:`content` methods of ``cls`` and its
    bases (a subclass's own wins; worked out once per class: read it, never change it)."""
    found: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        for attr, value in vars(klass).items():
            for name in getattr(value, _CONTENT_ATTR, ()):
                found[name] = attr
    return found
