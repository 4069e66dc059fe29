"""Robot-assisted bite acquisition (paper section VI): skewer, scoop and twirl, a hard drawing
query that assists every skill and an easy shape question that only engages.

The options select one of two models of the robot (``model``):

* ``abstract`` (the default, the paper's simulation study): an attempt succeeds without help
  with probability ``p_success``, the confidence is a noisy binary estimate of that outcome
  (TPR/FPR), and a task-assistive answer makes the attempt succeed with ``p_assisted``. This
  module holds it.
* ``embodied``: a plate of food, a skill-parameter estimator with Monte-Carlo-dropout confidence,
  arm motions planned with IK and success decided by geometry (:mod:`empc_feeding.embodied`).
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator, model_validator

from empc_core.defaults import DefaultedOptions, package_yaml

from empc_core.domain import (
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
    content,
)
from empc_core.interactions import InteractionSpec

from .acquisition import AcquisitionOptions
from .execution import ExecutionOptions, placement_problems
from .geometry import GeometryOptions
from .interactions import TransparentInteractions
from .perception import PerceptionOptions
from .plates import FoodType, Plate, resolve_plate
from .plates import food_types as _food_types
from .render import RenderOptions

__all__ = ["FeedingOptions", "NoisyBinaryConfidence", "FeedingDomain", "feeding_defaults", "feeding_library",
           "feeding_prompt"]


def feeding_defaults() -> dict[str, Any]:
    """A fresh copy of ``defaults.yaml`` with the food types of ``plates.yaml``."""
    return {**package_yaml(__package__), "food_types": _food_types()}


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ConfidenceOptions(_Strict):
    model: Literal["abstract"] = Field(description="abstract: noisy binary estimate of the true outcome")
    tpr: float = Field(ge=0, le=1, description="P(C = 1 | the attempt would succeed)")
    fpr: float = Field(ge=0, le=1, description="P(C = 1 | the attempt would fail)")


class Food(_Strict):
    name: str
    skill: str
    shape: str


class FeedingOptions(DefaultedOptions):
    """Options of the feeding domain; defaults in ``empc_feeding/defaults.yaml`` (and the food
    types of ``plates.yaml``).

    ``model`` selects the abstract model (``confidence``, ``p_success``, ``p_assisted``,
    ``foods``) or the embodied one (``plate``, ``food_types``, ``geometry``, ``perception``,
    ``acquisition``, ``execution``, ``render``); the skills, queries, prompts and shapes serve
    both. With the embodied model every item of the plate must be on it and within the arm's
    reach; that is checked here, when the config is loaded.
    """

    skills: dict[str, str]
    queries: dict[str, InteractionSpec]
    prompts: dict[str, str | dict[str, str]]
    shapes: list[str] = Field(min_length=2)
    confidence: ConfidenceOptions
    p_success: float = Field(ge=0, le=1, description="P(a skill succeeds without asking)")
    p_assisted: float = Field(ge=0, le=1, description="P(success | a task-assistive answer was used)")
    foods: list[Food] = Field(min_length=1, description="what the abstract model's plans draw from")
    model: Literal["abstract", "embodied"] = Field(description="the abstract outcome model or the embodied plate")
    food_types: dict[str, FoodType] = Field(description="colour and estimator errors per food (plates.yaml)")
    geometry: GeometryOptions
    perception: PerceptionOptions
    acquisition: AcquisitionOptions
    execution: ExecutionOptions
    render: RenderOptions
    plate: Plate = Field(description="a preset of plates.yaml by name, or a plate inline (embodied model)")

    @classmethod
    def defaults(cls) -> dict[str, Any]:
        return feeding_defaults()

    @field_validator("plate", mode="before")
    @classmethod
    def _preset(cls, value: Any) -> Any:
        return resolve_plate(value) if isinstance(value, str) else value

    @field_validator("plate")
    @classmethod
    def _placed(cls, plate: Plate, info: ValidationInfo) -> Plate:
        # The fields this check reads are declared before ``plate``; one that failed is absent
        # and is reported on its own. The abstract model never reads the plate: a run that
        # changes the skills or shapes must not trip over the default preset.
        data = info.data
        if data.get("model") != "embodied":
            return plate
        problems = []
        for item in plate.items:
            for kind, known, value in (("food type", data.get("food_types"), item.food),
                                       ("skill", data.get("skills"), item.skill),
                                       ("shape", data.get("shapes"), item.shape)):
                if known is not None and value not in known:
                    problems.append(f"item {item.name!r} has {kind} {value!r}; known are {sorted(known)}")
        if not problems and {"acquisition", "execution"} <= set(data):
            problems = placement_problems(plate, data["acquisition"], data["execution"])
        if problems:
            raise ValueError("; ".join(problems))
        return plate

    @model_validator(mode="after")
    def _consistent(self) -> "FeedingOptions":
        for food in self.foods:
            if food.skill not in self.skills:
                raise ValueError(f"food {food.name!r} needs skill {food.skill!r}; skills are {sorted(self.skills)}")
            if food.shape not in self.shapes:
                raise ValueError(f"food {food.name!r} has shape {food.shape!r}; shapes are {self.shapes}")
        for name, q in self.queries.items():
            q.check_skills(name, self.skills)
        return self


class NoisyBinaryConfidence(ConfidenceModel):
    """``C = 1`` with probability TPR when the attempt would succeed and FPR when it would
    fail (the paper's simulation study)."""

    def __init__(self, tpr: float, fpr: float):
        self.tpr, self.fpr = tpr, fpr

    def confidence(self, attempt: Attempt, rng: np.random.Generator) -> float:
        p = self.tpr if attempt.latent["would_succeed"] else self.fpr
        return float(rng.random() < p)


def feeding_library(options: FeedingOptions) -> tuple[SkillLibrary, QuerySet]:
    """The skill library and the query set the options declare (the same for both models)."""
    skills = SkillLibrary(Skill(n, d) for n, d in options.skills.items())
    queries = QuerySet((q.interaction(n) for n, q in options.queries.items()), skills)
    return skills, queries


def feeding_prompt(options: FeedingOptions, query: InteractionType, skill: str) -> str:
    """The prompt of ``query`` for ``skill`` (a per-skill prompt falls back to its first entry)."""
    prompt = options.prompts.get(query.name, query.name)
    if isinstance(prompt, dict):
        prompt = prompt.get(skill, next(iter(prompt.values())))
    return prompt


#: The abstract model's plans by (foods, skills, picks), per process (emptied at 4096).
_PLANS: dict[tuple, TaskPlan] = {}


class FeedingDomain(TransparentInteractions, Domain):
    """Bite acquisition with the abstract confidence model.

    Content per interaction type: ``shape_mcq`` (the food's shape, engagement-only) and
    ``draw_points`` (the drawing, task-assistive), and the transparent ``which_next``,
    ``bite_size`` and ``explain_next`` (:mod:`empc_feeding.interactions`)."""

    name = "feeding"

    def __init__(self, options: FeedingOptions, context: DomainContext):
        self.options = options
        self.steps = context.steps
        self.skills, self.queries = feeding_library(options)
        self.confidence_model = NoisyBinaryConfidence(options.confidence.tpr, options.confidence.fpr)
        self._menu_of: object = None
        self._menu: tuple = ()

    def task_plan(self, rng: np.random.Generator) -> TaskPlan:
        foods = self.options.foods
        picks = tuple(rng.integers(len(foods), size=self.steps).tolist())
        # a plan is a function of the foods, the skills and the picks: the study's conditions,
        # which draw the same picks for the same seed, share one (read-only, like every plan)
        if self._menu_of is not foods:  # (the foods' part of the key, once per list of foods)
            self._menu_of, self._menu = foods, (tuple((f.name, f.skill, f.shape) for f in foods), self.skills.names)
        key = (*self._menu, picks)
        plan = _PLANS.get(key)
        if plan is None:
            steps = [
                TaskStep(t + 1, foods[i].skill, f"{foods[i].name}_{t + 1}", {"food": foods[i].name, "shape": foods[i].shape})
                for t, i in enumerate(picks)
            ]
            plan = TaskPlan(steps, self.skills)
            if len(_PLANS) >= 4096:
                _PLANS.clear()
            _PLANS[key] = plan
        return plan

    def prepare_attempt(self, step: TaskStep, index: int, rng: np.random.Generator) -> Attempt:
        return Attempt(step, index, observation=None, latent={"would_succeed": bool(rng.random() < self.options.p_success)})

    @content("shape_mcq")
    def _shape_question(self, query: InteractionType, attempt: Attempt) -> QueryRequest:
        return QueryRequest(query, attempt.step, attempt.index, feeding_prompt(self.options, query, attempt.step.skill),
                            options=list(self.options.shapes), truth=attempt.step.info.get("shape"))

    @content("draw_points")
    def _drawing(self, query: InteractionType, attempt: Attempt) -> QueryRequest:
        return QueryRequest(query, attempt.step, attempt.index, feeding_prompt(self.options, query, attempt.step.skill),
                            truth=None)

    def execute(self, attempt: Attempt, answer: Answer | None, rng: np.random.Generator) -> AttemptResult:
        if answer is not None and answer.correct is not False:
            ok = bool(rng.random() < self.options.p_assisted)
            return AttemptResult(ok, used_answer=True, reason="" if ok else "assisted attempt failed")
        ok = attempt.latent["would_succeed"]
        return AttemptResult(ok, used_answer=answer is not None, reason="" if ok else "skill failed")
