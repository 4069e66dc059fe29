"""Shared control, a plugin of its own (a test of the plugin contract): the person nudges where
the fork goes in. It adds one interaction type, ``nudge`` (form ``choice``, effect
``parameter``), to the embodied feeding domain, with its own content (its prompt, its choices,
the item's picture) and its own effect (the coming attempt's contact point moves), through
``@content``, ``Domain.on_answer`` and ``execute``: nothing of the core is edited."""

from __future__ import annotations

import dataclasses

import numpy as np

from empc_core.domain import InteractionType, PlanRevision, QueryRequest, QuerySet, content
from empc_core.hookspecs import hookimpl
from empc_feeding.acquisition import Action
from empc_feeding.domain import FeedingOptions
from empc_feeding.embodied import EmbodiedFeedingDomain

__all__ = ["NUDGE", "NUDGES", "SharedControlFeeding", "empc_register_domains"]

#: The choices, as the person sees the item's picture, and how far each moves the contact point,
#: plate frame [m] (plate +x is image up, +y image left: docs/feeding.md).
NUDGES: dict[str, tuple[float, float]] = {
    "A bit to the left": (0.0, 0.004), "A bit to the right": (0.0, -0.004),
    "A bit further": (0.004, 0.0), "A bit closer": (-0.004, 0.0), "Right there": (0.0, 0.0)}

NUDGE = InteractionType("nudge", 0.8, 0.8, 0.6, form="choice", effect="parameter")


class SharedControlFeeding(EmbodiedFeedingDomain):
    """The embodied feeding domain with ``nudge`` beside its own interactions."""

    def __init__(self, options, context):
        super().__init__(options, context)
        self.queries = QuerySet([*self.queries, NUDGE], self.skills)

    @content("nudge")
    def _nudge(self, interaction, attempt):
        step = attempt.step
        item = self.plate.item(step.info["item"])
        words = item.name.replace("_", " ")
        return QueryRequest(interaction, step, attempt.index, f"Where should the fork go into the {words}?",
                            options=list(NUDGES), image=self.crops[item.name].image, truth="Right there",
                            subject=words)

    def on_answer(self, interaction, answer, attempt, remaining):
        if interaction.name != "nudge" or answer.value not in NUDGES:
            return super().on_answer(interaction, answer, attempt, remaining)
        now = remaining[0]
        revised = dataclasses.replace(now, info={**now.info, "nudge_m": list(NUDGES[answer.value])})
        return PlanRevision((revised, *remaining[1:]), f"the person nudged the fork: {answer.value.lower()}")

    def execute(self, attempt, answer, rng):
        shift = attempt.step.info.get("nudge_m")
        if shift and answer is None:  # the estimate's contact point, moved as the person said
            seen = attempt.observation
            moved = Action(seen.action.points + np.asarray(shift, dtype=float), seen.action.angle)
            attempt.observation = dataclasses.replace(seen, action=moved)
        return super().execute(attempt, answer, rng)


def _shared(options, context):
    return SharedControlFeeding(options, context)


_shared.Options = FeedingOptions


@hookimpl
def empc_register_domains(register):
    register("feeding_shared", _shared)
