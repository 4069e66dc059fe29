"""The small interfaces a task domain fills in.

Only these change from one task to another (the paper's appendix, "Adapting E-MPC"): the skill
library, the query set and the confidence model, plus the task plan and how an attempt runs.
The controller never sees a domain; the session translates between them.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from . import compat
from .drivers.base import Driver, InstantDriver
from .drivers.motion import Motion, MotionOutcome
from .errors import ConfigError, PluginContractError
from .interactions import (EFFECTS, FORMS, Effect, Form, InteractionType, PlanRevision, content,
                           content_names)

__all__ = [
    "Skill",
    "SkillLibrary",
    "InteractionType",
    "FORMS",
    "EFFECTS",
    "Form",
    "Effect",
    "PlanRevision",
    "content",
    "QuerySet",
    "TaskStep",
    "TaskPlan",
    "Attempt",
    "QueryRequest",
    "Answer",
    "NoAnswer",
    "AttemptResult",
    "Motion",
    "MotionOutcome",
    "ConfidenceModel",
    "Domain",
    "DomainContext",
]

@dataclass(frozen=True)
class Skill:
    """One skill ``φ`` of the robot's skill library ``S``."""

    name: str
    description: str = ""


class SkillLibrary:
    """The skill library ``S``: skills by name, in declaration order."""

    def __init__(self, skills: Iterable[Skill]):
        self._skills: dict[str, Skill] = {}
        for skill in skills:
            if skill.name in self._skills:
                raise ConfigError(f"skill {skill.name!r} is declared twice")
            self._skills[skill.name] = skill
        if not self._skills:
            raise ConfigError("a skill library needs at least one skill")

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self._skills)

    def __contains__(self, name: object) -> bool:
        return name in self._skills

    def __iter__(self):
        return iter(self._skills.values())

    def __len__(self) -> int:
        return len(self._skills)

    def get(self, name: str) -> Skill:
        try:
            return self._skills[name]
        except KeyError:
            raise ConfigError(f"unknown skill {name!r}; the skill library has {list(self._skills)}") from None


class QuerySet:
    """The query set ``Q`` (without the no-query action ``0``), in declaration order."""

    def __init__(self, queries: Iterable[InteractionType], skills: SkillLibrary | None = None):
        self._queries: dict[str, InteractionType] = {}
        for q in queries:
            if q.name in self._queries:
                raise ConfigError(f"query type {q.name!r} is declared twice")
            if skills is not None:
                unknown = sorted(q.assists - set(skills.names))
                if unknown:
                    raise ConfigError(
                        f"query type {q.name!r} assists unknown skills {unknown}; skills are {list(skills.names)}"
                    )
            self._queries[q.name] = q

    def __iter__(self):
        return iter(self._queries.values())

    def __len__(self) -> int:
        return len(self._queries)

    def __contains__(self, name: object) -> bool:
        return name in self._queries

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self._queries)

    def get(self, name: str) -> InteractionType:
        try:
            return self._queries[name]
        except KeyError:
            raise ConfigError(f"unknown query type {name!r}; the query set has {list(self._queries)}") from None

    def task_assistive(self, skill: str) -> list[InteractionType]:
        """``Q^{assist, φ}``: the queries task-assistive for ``skill``."""
        return [q for q in self._queries.values() if q.is_task_assistive(skill)]

    def with_impacts(self, impacts: dict[str, float]) -> "QuerySet":
        """A copy with per-user calibrated impacts ``K(q)``; unknown names are an error."""
        unknown = sorted(set(impacts) - set(self._queries))
        if unknown:
            raise ConfigError(f"impacts given for unknown query types {unknown}; the query set has {list(self._queries)}")
        from dataclasses import replace

        return QuerySet(replace(q, impact=float(impacts.get(q.name, q.impact))) for q in self._queries.values())


@dataclass(frozen=True)
class TaskStep:
    """One planning step of the task: the skill to run and what it acts on."""

    index: int
    skill: str
    target: str = ""
    info: dict[str, Any] = field(default_factory=dict)


class TaskPlan:
    """The task plan: ``T`` steps, each naming a skill of the library."""

    def __init__(self, steps: Sequence[TaskStep], skills: SkillLibrary):
        for step in steps:
            skills.get(step.skill)
        self.steps: tuple[TaskStep, ...] = tuple(steps)

    def __len__(self) -> int:
        return len(self.steps)

    def __iter__(self):
        return iter(self.steps)

    def __getitem__(self, i: int) -> TaskStep:
        return self.steps[i]


@dataclass
class Attempt:
    """One attempt at a step's skill, before it runs.

    ``observation`` is what the robot perceives (the confidence model reads it); ``latent``
    holds simulation ground truth that neither the confidence model nor the policy may read
    (e.g. whether the autonomous attempt would succeed).
    """

    step: TaskStep
    index: int
    observation: Any = None
    latent: dict[str, Any] = field(default_factory=dict)


@dataclass
class QueryRequest:
    """What a responder is shown: the prompt, the interaction's form and its content.

    ``truth`` is the correct answer where the simulation knows it (a simulated user answers from
    it; a tablet never shows it).

    Optional, for a person's screen: ``subject``, the item's name in plain words (``"turkey"``;
    the tablet announces a new question with it), and ``context_image``, a wider picture
    ((H, W, 3) uint8, e.g. the whole plate with the item highlighted) shown beside ``image``,
    which stays the picture drawn on.

    ``check``, optional: ``check(value) -> str | None``, why a well-formed answer ``value``
    cannot be used (e.g. a drawn point where the camera measured no depth), said to the person
    in the second person ("The camera could not measure ... Please tap again ..."), or None when
    it can. A responder that lets the person answer again (the tablet) refuses such an answer,
    shows the reason and keeps the question open; the answers it refused are in the ``answer``
    event's ``details["asked_again"]``. Other responders ignore it, so ``execute`` must still
    cope with an answer it cannot use."""

    query: InteractionType
    step: TaskStep
    attempt: int
    prompt: str
    options: list[str] | None = None
    image: np.ndarray | None = None
    fields: dict[str, Any] = field(default_factory=dict)
    truth: Any = None
    subject: str = ""
    context_image: np.ndarray | None = None
    check: Callable[[Any], str | None] | None = None


@dataclass
class Answer:
    """A responder's answer to one query.

    ``details`` is what the responder wants in the session log beside the answer (e.g. how the
    question was shown: ``{"labelled_engagement_only": true}``); JSON-serialisable."""

    query: str
    value: Any
    source: str
    response_time_s: float = 0.0
    correct: bool | None = None
    details: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class NoAnswer:
    """What a responder returns when no answer came, and why (e.g. a question that lapsed); the
    attempt runs as if nothing had been asked and ``reason`` (and ``details``, as for
    :class:`Answer`) go into the session log."""

    reason: str
    details: dict[str, Any] = field(default_factory=dict)


@dataclass
class AttemptResult:
    """The outcome of one attempt; ``reason`` says why it failed (or ``""``).

    ``stopped``: the attempt's motion was stopped (Stop, a fault, a lost link) before it
    finished; such an attempt is neither a success nor a failure: it uses no retry, the session
    logs it as ``motion_stopped``, holds until Continue and does it again. ``motion`` is the
    driver's outcome of that motion (where the arm stopped)."""

    success: bool
    used_answer: bool = False
    reason: str = ""
    info: dict[str, Any] = field(default_factory=dict)
    stopped: bool = False
    motion: MotionOutcome | None = None

    @classmethod
    def stopped_motion(cls, outcome: MotionOutcome, info: dict[str, Any] | None = None) -> "AttemptResult":
        """The result of an attempt whose motion ``outcome`` was stopped (``Domain.move``)."""
        return cls(False, reason=outcome.reason or "stopped", info=dict(info or {}), stopped=True, motion=outcome)


class ConfidenceModel(ABC):
    """The skill confidence ``C(φ, o) ∈ [0, 1]``."""

    @abstractmethod
    def confidence(self, attempt: Attempt, rng: np.random.Generator) -> float:
        """Confidence of the attempt about to run, from its observation."""

    def predict(self, step: TaskStep) -> float | None:
        """Confidence predicted for ``step`` before it is reached (asked once per run for every
        step), or ``None`` when the model makes no prediction: then the controller does not
        force assistance there (``paper-notes`` §4)."""
        return None

    def floor(self, skill: str) -> float | None:
        """The lowest confidence :meth:`confidence` (and :meth:`predict`) can give an attempt at
        ``skill``, or ``None`` when the model cannot promise one (the default).

        The task-success constraint (eq. 6) forces a task-assistive query when ``C(φ, o) ≤ τ_c``
        and the retries are used up, so a skill *can be forced* unless its floor lies above
        ``τ_c``. Every skill that can be forced needs a query task-assistive for it; the run is
        refused at config load otherwise. Declare a floor only for a skill whose confidence
        truly never falls that low (e.g. ``1.0`` for a skill the model is always sure of):
        a confidence below the declared floor is a contract error of the plugin."""
        return None


@dataclass(frozen=True)
class DomainContext:
    """What a domain factory is told about the run: the number of task steps ``T``."""

    steps: int


#: Domain classes already warned that they override ``query_request`` (once per class).
_WARNED: set[type] = set()


class Domain(ABC):
    """A task domain: skill library, query set, confidence model, task plan and execution.

    ``driver`` is the run's robot driver (:mod:`empc_core.drivers`), given by the session at
    the start of every run (:meth:`use_driver`); :meth:`move` carries a motion out through it."""

    name: str
    skills: SkillLibrary
    queries: QuerySet
    confidence_model: ConfidenceModel
    driver: "Driver | None" = None
    plan: tuple[TaskStep, ...] = ()
    #: the registered robot the domain's motions are for (its kinematic model, drawn by the
    #: monitor and the export, handed to a driver of a real arm); None: no robot
    robot: str | None = None
    #: that robot's home joint positions [rad], shape (n,); None: its chain's zeros
    robot_home: Sequence[float] | None = None

    @abstractmethod
    def task_plan(self, rng: np.random.Generator) -> TaskPlan:
        """The ``T`` steps of one run."""

    @abstractmethod
    def prepare_attempt(self, step: TaskStep, index: int, rng: np.random.Generator) -> Attempt:
        """Perceive and set up attempt ``index`` (0-based) of ``step``.

        ``rng`` here, in the confidence model and in :meth:`execute` is the attempt's world
        stream, the same for every policy; draw from it during the call, never keep it."""

    def add_content(self, name: str, provider: Callable[[InteractionType, Attempt], QueryRequest]) -> None:
        """Give ``provider(interaction, attempt) -> QueryRequest`` as this domain's content for
        the interaction type ``name`` (for types declared as data, e.g. in YAML; it wins over a
        :func:`~empc_core.interactions.content` method of the same name)."""
        self.__dict__.setdefault("_contents", {})[name] = provider

    def _provider(self, name: str) -> Callable[[InteractionType, Attempt], QueryRequest] | None:
        given = self.__dict__.get("_contents", {}).get(name)
        if given is not None:
            return given
        method = content_names(type(self)).get(name)
        return None if method is None else getattr(self, method)

    def query_request(self, query: InteractionType, attempt: Attempt) -> QueryRequest:
        """The content a responder is shown for ``query`` at ``attempt``: the domain's
        :func:`~empc_core.interactions.content` method for the type's name.

        Overriding it (content chosen in one method, often by the form) is the old way and is
        deprecated: mark one method per interaction type with ``@content(name)`` instead."""
        provider = self._provider(query.name)
        if provider is None:
            raise PluginContractError(
                f"domain {getattr(self, 'name', type(self).__name__)!r} gives no content for interaction type "
                f"{query.name!r}; it gives content for {self.content_names()} (mark a method "
                f"@content({query.name!r}))")
        return provider(query, attempt)

    def content_names(self) -> list[str]:
        """The interaction types this domain gives content for by name (sorted)."""
        return sorted({*content_names(type(self)), *self.__dict__.get("_contents", {})})

    def interaction_request(self, interaction: InteractionType, attempt: Attempt) -> QueryRequest:
        """What the session shows for ``interaction`` at ``attempt``: the content the domain
        gives for the type's name, else (the old path, deprecated) its own ``query_request``.
        A ``query_request`` set on the domain object itself (a wrapper around the method) is
        asked first: it is what whoever set it wants the session to show."""
        own = self.__dict__.get("query_request")
        if own is not None:
            return own(interaction, attempt)
        provider = self._provider(interaction.name)
        if provider is not None:
            return provider(interaction, attempt)
        if type(self).query_request is not Domain.query_request and type(self) not in _WARNED:
            _WARNED.add(type(self))
            compat.warn_old("Domain.query_request (overridden)", where=f"{type(self).__name__}.query_request gives "
                            f"content for interaction type {interaction.name!r}")
        return self.query_request(interaction, attempt)

    def gives_content(self, name: str) -> bool | None:
        """Whether the domain gives content for the interaction type ``name``: True or False
        for a domain whose content is its :func:`~empc_core.interactions.content` methods, None
        when it overrides ``query_request`` (the old path: it cannot be told before asking)."""
        if self._provider(name) is not None:
            return True
        return None if type(self).query_request is not Domain.query_request else False

    def offers(self, interaction: InteractionType, step: TaskStep) -> bool:
        """Whether ``interaction`` may be put to the person at ``step``: the policy decides
        (and plans the steps after it) without the types offered nowhere now. For a question
        that makes no sense at this point of the plan, e.g. "Which one next?" with one item
        left. The default offers every type at every step (and the session then asks nothing
        of the domain)."""
        return True

    @abstractmethod
    def execute(self, attempt: Attempt, answer: Answer | None, rng: np.random.Generator) -> AttemptResult:
        """Run the attempt; ``answer`` is the user's task-assistive answer when one was given."""

    def follow_plan(self, steps: Sequence[TaskStep]) -> None:
        """The plan the run follows (all ``T`` steps), told at the start of every run (a resumed
        run: with the revisions its log holds) and after every revision; content may read it
        (e.g. the items left). The default keeps it in :attr:`plan`."""
        self.plan = tuple(steps)

    def steps_after(self, step: TaskStep) -> tuple[TaskStep, ...]:
        """The steps of :attr:`plan` after ``step`` (by index); empty before :meth:`follow_plan`."""
        return tuple(s for s in getattr(self, "plan", ()) if s.index > step.index)

    def on_answer(self, interaction: InteractionType, answer: Answer, attempt: Attempt,
                  remaining: Sequence[TaskStep]) -> PlanRevision | None:
        """Every answer reaches the domain here, whatever the interaction's effect, right after
        it came (before the attempt runs). ``remaining`` are the plan's steps from the current
        one (``attempt.step``, index ``t``) to the last, as the session follows them.

        For an interaction of effect ``"plan"`` or ``"parameter"`` the domain may return a
        :class:`~empc_core.interactions.PlanRevision` of ``remaining``: the session logs it
        (``plan_revision``), follows it (the monitor, the tablet and a resumed run too) and runs
        the coming attempt with the current step as revised. Any other effect must return None
        (the session refuses a revision from it). The default returns None."""
        return None

    def on_stop(self, source: str) -> None:
        """The user or the operator pressed Stop (``source``: ``"tablet"``, ``"monitor"``, ...).

        Called at once, from the thread that received the press (not the session's), while
        :meth:`execute` may be running: a domain driving a real robot cancels or halts its
        motion here. The session itself holds before its next decision or motion until
        :meth:`on_continue`. The default does nothing (a simulated arm needs nothing)."""

    def on_continue(self, source: str) -> None:
        """Continue was pressed after a Stop; the session goes on from where it held. The
        default does nothing."""

    def use_driver(self, driver: "Driver") -> None:
        """The session hands the run's driver over before every run (the default keeps it in
        :attr:`driver`)."""
        self.driver = driver

    def end_run(self) -> None:
        """The run ended, however it ended (after the driver's ``end_run``): end what the run
        used, e.g. a camera's run (:meth:`empc_core.perception.Camera.end_run`), so that nothing
        of it goes on after. The default does nothing."""

    def move(self, motion: Motion) -> MotionOutcome:
        """Carry ``motion`` out through the run's driver (played at once by an
        :class:`~empc_core.drivers.base.InstantDriver` when the domain runs without a session) and
        return how it ended. Call it from :meth:`execute` before changing any state of the world:
        on a ``stopped`` outcome return ``AttemptResult.stopped_motion(outcome)`` at once."""
        driver = self.driver
        if driver is None:
            driver = self.driver = InstantDriver()
        return driver.run(motion)

    def safe_motion(self, attempt: Attempt, stopped: MotionOutcome) -> Motion | None:
        """The motion from where ``attempt``'s motion was stopped (``stopped.positions``, [rad],
        None when unknown) to a safe state the attempt can be done again from, after Continue;
        None when there is none to make (the default). The feeding domain lifts the utensil
        and goes back above the plate."""
        return None


def __getattr__(name: str) -> Any:
    return compat.old_attribute(__name__, name)  # the former names (InteractionType, ...): empc_core.compat
