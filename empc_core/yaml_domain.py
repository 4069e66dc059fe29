"""A domain declared entirely in YAML: ``domain: {name: yaml, options: {...}}``.

The options list the skill library, the query set (``q_d``, ``q_rd``, impact ``K(q)``, the
skills each query is task-assistive for), a confidence model chosen from the built-in ones and
the task plan. Outcomes are simulated as in the paper's study: an attempt at skill ``φ`` succeeds
unassisted with ``p_success[φ]``; a task-assistive answer makes it succeed with ``p_assisted``.

Built-in confidence models (``confidence.model``):

* ``noisy_binary``: ``C = 1`` with probability ``tpr`` when the attempt would succeed, ``fpr``
  when it would fail (the paper's simulation study);
* ``oracle``: ``C`` is the attempt's true outcome;
* ``constant``: ``C = value`` whatever happens (a robot that cannot tell).

Each declares its floor (``ConfidenceModel.floor``): the lowest confidence it can give a skill,
from the skill's ``p_success`` (e.g. ``oracle`` is always 1 for a skill with ``p_success: 1``), so
that only a skill whose confidence can fall to ``τ_c`` or below needs a task-assistive query.
"""

from __future__ import annotations

from typing import Annotated, Any, Callable, Literal, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from .interactions import InteractionSpec
from .domain import (
    Answer,
    Attempt,
    AttemptResult,
    ConfidenceModel,
    Domain,
    DomainContext,
    QueryRequest,
    QuerySet,
    InteractionType,
    Skill,
    SkillLibrary,
    TaskPlan,
    TaskStep,
)

__all__ = ["YamlDomainOptions", "YamlDomain", "NoisyBinary", "Oracle", "Constant"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class QuerySpec(InteractionSpec):
    """An interaction type of a YAML domain: the shared schema (:class:`InteractionSpec`) and
    what the person is shown. A YAML domain cannot revise its plan, so its effects are
    ``assist`` and ``none``."""

    prompt: str = Field("", description="what the user is asked (or told, for an explanation)")
    options: list[str] = Field(default_factory=list, description="choices of a multiple-choice query")


class NoisyBinarySpec(_Strict):
    model: Literal["noisy_binary"]
    tpr: float = Field(ge=0, le=1, description="P(C = 1 | the attempt would succeed)")
    fpr: float = Field(ge=0, le=1, description="P(C = 1 | the attempt would fail)")


class OracleSpec(_Strict):
    model: Literal["oracle"]


class ConstantSpec(_Strict):
    model: Literal["constant"]
    value: float = Field(ge=0, le=1)


ConfidenceSpec = Annotated[Union[NoisyBinarySpec, OracleSpec, ConstantSpec], Field(discriminator="model")]


class YamlDomainOptions(_Strict):
    """A whole domain: skills, queries, confidence, outcomes and the plan."""

    name: str = Field("yaml", description="the domain's name in logs")
    skills: dict[str, str] = Field(min_length=1, description="skill name -> description")
    queries: dict[str, QuerySpec] = Field(min_length=1)
    confidence: ConfidenceSpec
    p_success: float | dict[str, float] = Field(description="P(unassisted success), one number or per skill")
    p_assisted: float = Field(ge=0, le=1, description="P(success | a task-assistive answer was used)")
    plan: list[str] = Field(min_length=1, description="skills in order; repeated to fill the run's task.steps")

    @model_validator(mode="after")
    def _consistent(self) -> "YamlDomainOptions":
        known = set(self.skills)
        for name, q in self.queries.items():
            q.check_skills(name, known)
            kind = q.interaction(name)
            if kind.changes_task:
                raise ValueError(f"query {name!r} has effect {kind.effect!r}: a YAML domain cannot revise its plan "
                                 "(that needs a domain plugin's Domain.on_answer); its effects are assist and none")
            if kind.form == "choice" and len(q.options) < 2:
                raise ValueError(f"query {name!r} is multiple choice and needs at least 2 options")
        bad = sorted(set(self.plan) - known)
        if bad:
            raise ValueError(f"plan names unknown skills {bad}; skills are {sorted(known)}")
        probs = self.p_success if isinstance(self.p_success, dict) else {s: self.p_success for s in known}
        missing = sorted(known - set(probs))
        if missing:
            raise ValueError(f"p_success misses skills {missing}")
        for skill, p in probs.items():
            if skill not in known or not 0.0 <= p <= 1.0:
                raise ValueError(f"p_success[{skill!r}] must be a known skill with a value in [0, 1], got {p}")
        return self

    def success_probability(self, skill: str) -> float:
        return self.p_success[skill] if isinstance(self.p_success, dict) else float(self.p_success)


class NoisyBinary(ConfidenceModel):
    """``C = 1`` with probability ``tpr`` when the attempt would succeed, ``fpr`` when it would
    fail; ``p_success`` (skill -> P(success)), when given, sharpens :meth:`floor`."""

    def __init__(self, tpr: float, fpr: float, p_success: Callable[[str], float] | None = None):
        self.tpr, self.fpr = tpr, fpr
        self.p_success = p_success

    def confidence(self, attempt: Attempt, rng: np.random.Generator) -> float:
        return float(rng.random() < (self.tpr if attempt.latent["would_succeed"] else self.fpr))

    def floor(self, skill: str) -> float | None:
        """0 when ``C = 0`` can happen (an attempt that would succeed with ``tpr < 1``, or one that
        would fail with ``fpr < 1``), else 1."""
        p = self.p_success(skill) if self.p_success is not None else 0.5
        can_be_zero = (p > 0.0 and self.tpr < 1.0) or (p < 1.0 and self.fpr < 1.0)
        return 0.0 if can_be_zero else 1.0


class Oracle(ConfidenceModel):
    """``C`` is the attempt's true outcome; ``p_success`` as for :class:`NoisyBinary`."""

    def __init__(self, p_success: Callable[[str], float] | None = None):
        self.p_success = p_success

    def confidence(self, attempt: Attempt, rng: np.random.Generator) -> float:
        return float(attempt.latent["would_succeed"])

    def floor(self, skill: str) -> float | None:
        """1 for a skill that always succeeds (``p_success`` 1), else 0."""
        return 1.0 if self.p_success is not None and self.p_success(skill) >= 1.0 else 0.0


class Constant(ConfidenceModel):
    """``C = value`` whatever happens."""

    def __init__(self, value: float):
        self.value = value

    def confidence(self, attempt: Attempt, rng: np.random.Generator) -> float:
        return self.value

    def floor(self, skill: str) -> float | None:
        return float(self.value)


def _confidence_model(spec, p_success: Callable[[str], float]) -> ConfidenceModel:
    if spec.model == "noisy_binary":
        return NoisyBinary(spec.tpr, spec.fpr, p_success)
    if spec.model == "oracle":
        return Oracle(p_success)
    return Constant(spec.value)


class YamlDomain(Domain):
    """The domain a :class:`YamlDomainOptions` declares."""

    def __init__(self, options: YamlDomainOptions, context: DomainContext):
        self.options = options
        self.name = options.name
        self.steps = context.steps
        self.skills = SkillLibrary(Skill(n, d) for n, d in options.skills.items())
        self.queries = QuerySet((q.interaction(n) for n, q in options.queries.items()), self.skills)
        self.confidence_model = _confidence_model(options.confidence, options.success_probability)
        for name in self.queries.names:  # content per interaction type, from its own declaration
            self.add_content(name, self._declared_content)

    def task_plan(self, rng: np.random.Generator) -> TaskPlan:
        plan = self.options.plan
        return TaskPlan([TaskStep(t + 1, plan[t % len(plan)], f"{plan[t % len(plan)]}_{t + 1}")
                         for t in range(self.steps)], self.skills)

    def prepare_attempt(self, step: TaskStep, index: int, rng: np.random.Generator) -> Attempt:
        p = self.options.success_probability(step.skill)
        return Attempt(step, index, latent={"would_succeed": bool(rng.random() < p)})

    def _declared_content(self, query: InteractionType, attempt: Attempt) -> QueryRequest:
        """The prompt and options the type's own declaration gives; the simulated truth of a
        choice cycles through its options with the step, a yes/no's is the attempt's outcome."""
        spec = self.options.queries[query.name]
        truth: Any = None
        if query.form == "choice":
            truth = spec.options[attempt.step.index % len(spec.options)]
        elif query.form == "yes_no":
            truth = bool(attempt.latent["would_succeed"])
        return QueryRequest(query, attempt.step, attempt.index, spec.prompt or query.name,
                            options=list(spec.options) or None, truth=truth)

    def execute(self, attempt: Attempt, answer: Answer | None, rng: np.random.Generator) -> AttemptResult:
        if answer is not None and answer.correct is not False:
            ok = bool(rng.random() < self.options.p_assisted)
            return AttemptResult(ok, used_answer=True, reason="" if ok else "assisted attempt failed")
        ok = attempt.latent["would_succeed"]
        return AttemptResult(ok, used_answer=answer is not None, reason="" if ok else "skill failed")
