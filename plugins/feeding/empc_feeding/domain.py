"""Robot-assisted bite acquisition (paper section VI): skewer, scoop and twirl, a hard drawing
query that assists every skill and an easy shape question that only engages.

This is the abstract form used by the paper's simulation study: an attempt succeeds without help
with probability ``p_success``, the confidence is a noisy binary estimate of that outcome
(TPR/FPR), and a task-assistive answer makes the attempt succeed with ``p_assisted``.
"""

from __future__ import annotations

import copy
from functools import lru_cache
from importlib.resources import files
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, model_validator

from empc_core.domain import (
    Answer,
    Attempt,
    AttemptResult,
    ConfidenceModel,
    Domain,
    DomainContext,
    QueryRequest,
    QuerySet,
    QueryType,
    Skill,
    SkillLibrary,
    TaskPlan,
    TaskStep,
)

__all__ = ["FeedingOptions", "NoisyBinaryConfidence", "FeedingDomain", "feeding_defaults"]


@lru_cache(maxsize=None)
def _parsed_defaults() -> dict[str, Any]:
    return yaml.safe_load(files(__package__).joinpath("defaults.yaml").read_text(encoding="utf-8"))


def feeding_defaults() -> dict[str, Any]:
    """A fresh copy of ``defaults.yaml``."""
    return copy.deepcopy(_parsed_defaults())


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class QueryOptions(_Strict):
    q_d: float = Field(ge=0, description="query difficulty")
    q_rd: float = Field(ge=0, description="query response difficulty")
    impact: float = Field(ge=0, le=1, description="default impact K(q) (a persona may override it)")
    assists: list[str] = Field(description="skills this query is task-assistive for")
    answer_kind: Literal["choice", "points", "yes_no"]


class ConfidenceOptions(_Strict):
    model: Literal["abstract"] = Field(description="abstract: noisy binary estimate of the true outcome")
    tpr: float = Field(ge=0, le=1, description="P(C = 1 | the attempt would succeed)")
    fpr: float = Field(ge=0, le=1, description="P(C = 1 | the attempt would fail)")


class Food(_Strict):
    name: str
    skill: str
    shape: str


class FeedingOptions(_Strict):
    """Options of the feeding domain; defaults in ``empc_feeding/defaults.yaml``."""

    skills: dict[str, str]
    queries: dict[str, QueryOptions]
    prompts: dict[str, str | dict[str, str]]
    shapes: list[str] = Field(min_length=2)
    confidence: ConfidenceOptions
    p_success: float = Field(ge=0, le=1, description="P(a skill succeeds without asking)")
    p_assisted: float = Field(ge=0, le=1, description="P(success | a task-assistive answer was used)")
    foods: list[Food] = Field(min_length=1)

    @model_validator(mode="before")
    @classmethod
    def _merge_defaults(cls, data: Any) -> Any:
        if isinstance(data, dict):
            from empc_core.defaults import deep_merge

            return deep_merge(feeding_defaults(), data)
        return data

    @model_validator(mode="after")
    def _consistent(self) -> "FeedingOptions":
        for food in self.foods:
            if food.skill not in self.skills:
                raise ValueError(f"food {food.name!r} needs skill {food.skill!r}; skills are {sorted(self.skills)}")
            if food.shape not in self.shapes:
                raise ValueError(f"food {food.name!r} has shape {food.shape!r}; shapes are {self.shapes}")
        for name, q in self.queries.items():
            bad = sorted(set(q.assists) - set(self.skills))
            if bad:
                raise ValueError(f"query {name!r} assists unknown skills {bad}; skills are {sorted(self.skills)}")
        return self


class NoisyBinaryConfidence(ConfidenceModel):
    """``C = 1`` with probability TPR when the attempt would succeed and FPR when it would
    fail (the paper's simulation study)."""

    def __init__(self, tpr: float, fpr: float):
        self.tpr, self.fpr = tpr, fpr

    def confidence(self, attempt: Attempt, rng: np.random.Generator) -> float:
        p = self.tpr if attempt.latent["would_succeed"] else self.fpr
        return float(rng.random() < p)


class FeedingDomain(Domain):
    """Bite acquisition with the abstract confidence model."""

    name = "feeding"

    def __init__(self, options: FeedingOptions, context: DomainContext):
        self.options = options
        self.steps = context.steps
        self.skills = SkillLibrary(Skill(n, d) for n, d in options.skills.items())
        self.queries = QuerySet(
            (QueryType(n, q.q_d, q.q_rd, q.impact, frozenset(q.assists), q.answer_kind) for n, q in options.queries.items()),
            self.skills,
        )
        self.confidence_model = NoisyBinaryConfidence(options.confidence.tpr, options.confidence.fpr)

    def task_plan(self, rng: np.random.Generator) -> TaskPlan:
        foods = self.options.foods
        picks = rng.integers(len(foods), size=self.steps)
        steps = [
            TaskStep(t + 1, foods[i].skill, f"{foods[i].name}_{t + 1}", {"food": foods[i].name, "shape": foods[i].shape})
            for t, i in enumerate(picks)
        ]
        return TaskPlan(steps, self.skills)

    def prepare_attempt(self, step: TaskStep, index: int, rng: np.random.Generator) -> Attempt:
        return Attempt(step, index, observation=None, latent={"would_succeed": bool(rng.random() < self.options.p_success)})

    def query_request(self, query: QueryType, attempt: Attempt) -> QueryRequest:
        prompt = self.options.prompts.get(query.name, query.name)
        if isinstance(prompt, dict):
            prompt = prompt.get(attempt.step.skill, next(iter(prompt.values())))
        if query.answer_kind == "choice":
            return QueryRequest(query, attempt.step, attempt.index, prompt, options=list(self.options.shapes),
                                truth=attempt.step.info.get("shape"))
        return QueryRequest(query, attempt.step, attempt.index, prompt, truth=None)

    def execute(self, attempt: Attempt, answer: Answer | None, rng: np.random.Generator) -> AttemptResult:
        if answer is not None and answer.correct is not False:
            ok = bool(rng.random() < self.options.p_assisted)
            return AttemptResult(ok, used_answer=True, reason="" if ok else "assisted attempt failed")
        ok = attempt.latent["would_succeed"]
        return AttemptResult(ok, used_answer=answer is not None, reason="" if ok else "skill failed")
