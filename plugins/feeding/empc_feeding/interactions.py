"""Transparent interactions of the feeding domain: the person decides something real, or is
told what comes next (issue 22; the paper's closing remark on transparency).

* ``which_next`` (form ``choice``, effect ``plan``): "Which one next?", a choice among the items
  left on the plate after the current bite; the answer moves the first bite of the chosen item
  to be the next step (the others keep their order). It is offered only while two items or
  more are left (:meth:`TransparentInteractions.offers`).
* ``bite_size`` (form ``choice``, effect ``parameter``): "A smaller or a bigger bite?"; the
  answer sets ``info["bite"]`` (``"smaller"``, ``"usual"`` or ``"bigger"``) of the current step,
  the acquisition about to run; ``execute`` passes it on with the motion.
* ``explain_next`` (form ``explanation``, effect ``none``): "I'll pick up the turkey next", said
  before the attempt; nothing to answer.

Their ``q_d``, ``q_rd`` and ``K(q)`` are declared by the config that enables them
(``configs/feeding_transparent.yaml``; the assumptions and their range in ``docs/model.md``):
the paper's feeding config and study ask only the shape question and the drawing.

The simulated person (``QueryRequest.truth``) keeps the plan: they choose the item planned
next and the usual bite, unless they err (``choice_error``).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Sequence

from empc_core.domain import Answer, Attempt, InteractionType, PlanRevision, QueryRequest, TaskStep, content

__all__ = ["TransparentInteractions", "BITE_SIZES", "item_of", "plain", "moved_first"]

#: The answers of ``bite_size`` and the ``info["bite"]`` each sets.
BITE_SIZES: dict[str, str] = {"A smaller bite": "smaller", "As usual": "usual", "A bigger bite": "bigger"}


def item_of(step: TaskStep) -> str:
    """The item a feeding step acts on (embodied: the plate's item; abstract: the food)."""
    return str(step.info.get("item") or step.info.get("food") or step.target)


def plain(name: str) -> str:
    """``"mashed_potato"`` → ``"mashed potato"``."""
    return name.replace("_", " ")


def moved_first(steps: Sequence[TaskStep], item: str) -> tuple[TaskStep, ...]:
    """``steps`` with the first one of ``item`` moved to the front, the others in their order,
    renumbered from ``steps[0].index`` (targets ``{item}_{t}`` as the plans name them)."""
    steps = tuple(steps)
    at = next((i for i, s in enumerate(steps) if item_of(s) == item), None)
    if at is None or not steps:
        return steps
    order = (steps[at], *steps[:at], *steps[at + 1:])
    first = steps[0].index
    return tuple(dataclasses.replace(s, index=first + i, target=f"{item_of(s)}_{first + i}")
                 for i, s in enumerate(order))


class TransparentInteractions:
    """The content and the effects of ``which_next``, ``bite_size`` and ``explain_next``, shared
    by both feeding models (mixed into :class:`~empc_feeding.domain.FeedingDomain` and
    :class:`~empc_feeding.embodied.EmbodiedFeedingDomain`). The domain's ``prompts`` give the
    words (``{item}``: the item in plain words)."""

    def _shown(self, attempt: Attempt) -> dict[str, Any]:
        """``subject`` (and the plate picture, embodied) of a request about ``attempt``."""
        return {"subject": plain(item_of(attempt.step))}

    def _words(self, name: str, default: str, **values: str) -> str:
        text = self.options.prompts.get(name, default)
        text = text if isinstance(text, str) else next(iter(text.values()))
        try:
            return text.format(**values)
        except (KeyError, IndexError, ValueError):
            return text

    def items_left(self, step: TaskStep) -> list[str]:
        """The distinct items of the steps after ``step``, in the order they come."""
        return list(dict.fromkeys(item_of(s) for s in self.steps_after(step)))

    def offers(self, interaction: InteractionType, step: TaskStep) -> bool:
        """``which_next`` only while there is a choice: two items or more left after ``step``
        (with one left, "Which one next?" would ask the person nothing)."""
        return interaction.name != "which_next" or len(self.items_left(step)) > 1

    @content("which_next")
    def _which_next(self, interaction: InteractionType, attempt: Attempt) -> QueryRequest:
        left = self.items_left(attempt.step)
        options = [plain(i) for i in left] or [plain(item_of(attempt.step))]
        return QueryRequest(interaction, attempt.step, attempt.index, self._words("which_next", "Which one next?"),
                            options=options, fields={"items": left or [item_of(attempt.step)]},
                            truth=options[0], **self._shown(attempt))

    @content("bite_size")
    def _bite_size(self, interaction: InteractionType, attempt: Attempt) -> QueryRequest:
        options = list(BITE_SIZES)
        return QueryRequest(interaction, attempt.step, attempt.index,
                            self._words("bite_size", "A smaller or a bigger bite?"), options=options,
                            truth="As usual", **self._shown(attempt))

    @content("explain_next")
    def _explain_next(self, interaction: InteractionType, attempt: Attempt) -> QueryRequest:
        item = plain(item_of(attempt.step))
        again = attempt.index > 0
        prompt = (self._words("explain_again", "I'll try the {item} again", item=item) if again
                  else self._words("explain_next", "I'll pick up the {item} next", item=item))
        return QueryRequest(interaction, attempt.step, attempt.index, prompt, **self._shown(attempt))

    def on_answer(self, interaction: InteractionType, answer: Answer, attempt: Attempt,
                  remaining: Sequence[TaskStep]) -> PlanRevision | None:
        """``which_next``: the chosen item next; ``bite_size``: the coming bite's size. Any other
        answer changes nothing here."""
        if interaction.name == "which_next" and len(remaining) > 1:
            chosen = next((item_of(s) for s in remaining[1:] if plain(item_of(s)) == answer.value), None)
            if chosen is None or item_of(remaining[1]) == chosen:
                return None  # the item planned next (or not one left): the plan stays as it is
            return PlanRevision((remaining[0], *moved_first(remaining[1:], chosen)),
                                f"the person chose the {plain(chosen)} next", {"chosen": chosen})
        if interaction.name == "bite_size" and answer.value in BITE_SIZES:
            current = remaining[0]
            bite = BITE_SIZES[answer.value]
            if current.info.get("bite", "usual") == bite:
                return None
            revised = dataclasses.replace(current, info={**current.info, "bite": bite})
            return PlanRevision((revised, *remaining[1:]), f"the person asked for {answer.value.lower()}",
                                {"bite": bite})
        return None
