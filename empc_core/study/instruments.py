"""Questionnaire items and validated instruments, with their wording and scoring.

An *item* is one question on the participant's tablet. Kinds:

* ``rating`` — a 1–5 scale (Likert), one large button per point, the anchors written out;
* ``yes_no`` — two buttons;
* ``level`` — 0–100 % in steps (``step``, default 10), set with "Less" / "More" buttons: the
  tablet's form of the paper's sliders, usable with limited hand movement;
* ``scale21`` — NASA-TLX's 0–100 scale in steps of 5 (21 marks), low/high anchors;
* ``choice`` — one of ``options`` (e.g. the preferred method, or a TLX pairwise comparison);
* ``text`` — free words (optional: "No comments" is an answer).

Every choice needs two taps: one selects, a separate "Save and go on" button sends.

Instruments (``questionnaires.after_condition`` / ``after_study`` in a study file):

* ``paper_post_method`` — the paper's five post-method questions (appendix), four 1–5
  ratings and the yes/no workload question, in its exact wording;
* ``nasa_tlx_raw`` — NASA-TLX's six subscales (Hart & Staveland 1988), 0–100 in steps of 5;
  score: their mean (Raw TLX, Hart 2006);
* ``nasa_tlx_weighted`` — the six subscales and the 15 pairwise comparisons "which
  contributed more to your workload"; weight of a subscale = times chosen (0–5, summing to
  15); score: Σ weight · rating / 15;
* ``sus`` — the System Usability Scale (Brooke 1996), ten 1–5 items; score:
  2.5 · (Σ_odd (x − 1) + Σ_even (5 − x)), in [0, 100];
* ``paper_post_study`` — the preferred method and free comments.
"""

from __future__ import annotations

from itertools import combinations
from typing import Any, Literal, Mapping

from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = ["Item", "INSTRUMENTS", "instrument_items", "expand_conditions", "TLX_TITLES", "TLX_SCALES", "tlx_pairs",
           "tlx_weights", "score_tlx_raw", "score_tlx_weighted", "score_sus", "score_instrument", "LIKERT_ANCHORS",
           "SCORES"]

ItemKind = Literal["rating", "yes_no", "level", "scale21", "choice", "text"]

LIKERT_ANCHORS = ("Not at all", "Slightly", "Moderately", "Very", "Extremely")


class Item(BaseModel):
    """One question. ``id`` names it in the outputs; ``prompt`` is shown as written."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    id: str = Field(pattern=r"^[a-z][a-z0-9_]*$", description="name in the outputs (lower case, digits, _)")
    kind: ItemKind
    prompt: str = Field(min_length=1, max_length=500)
    note: str = Field("", max_length=600, description="a line under the prompt")
    anchors: tuple[str, ...] = Field(default=(), description="rating: 5 labels; scale21: low and high")
    options: tuple[str, ...] = Field(default=(), description="choice: the options ('{conditions}': the study's)")
    step: int = Field(10, ge=1, le=50, description="level: the step [%]")
    start: int = Field(50, ge=0, le=100, description="level: where the setting starts [%]")
    required: bool = Field(True, description="False: the person may skip it (text is never required)")

    @model_validator(mode="after")
    def _shape(self) -> "Item":
        if self.kind == "rating" and self.anchors and len(self.anchors) != 5:
            raise ValueError(f"item {self.id!r}: a rating has 5 anchors, got {len(self.anchors)}")
        if self.kind == "scale21" and self.anchors and len(self.anchors) != 2:
            raise ValueError(f"item {self.id!r}: a 0-100 scale has 2 anchors (low, high), got {len(self.anchors)}")
        if self.kind == "choice" and len(self.options) < 2 and "{conditions}" not in self.options:
            raise ValueError(f"item {self.id!r}: a choice needs at least 2 options")
        if self.kind == "level" and (self.start % self.step or 100 % self.step):
            raise ValueError(f"item {self.id!r}: start ({self.start}) and 100 must be multiples of step ({self.step})")
        return self

    def allowed(self) -> str:
        """What an answer to this item may be, in words (for error messages)."""
        return {"rating": "a whole number 1 to 5", "yes_no": "true or false",
                "level": f"a multiple of {self.step} from 0 to 100",
                "scale21": "a multiple of 5 from 0 to 100", "choice": f"one of {list(self.options)}",
                "text": "text of at most 2000 characters"}[self.kind]

    def check(self, value: Any) -> str | None:
        """Why ``value`` cannot answer this item (None when it can; None answers a skippable item)."""
        if value is None:
            return None if not self.required or self.kind == "text" else "an answer is needed"
        ok = {
            "rating": lambda v: type(v) is int and 1 <= v <= 5,
            "yes_no": lambda v: type(v) is bool,
            "level": lambda v: type(v) is int and 0 <= v <= 100 and v % self.step == 0,
            "scale21": lambda v: type(v) is int and 0 <= v <= 100 and v % 5 == 0,
            "choice": lambda v: isinstance(v, str) and v in self.options,
            "text": lambda v: isinstance(v, str) and len(v) <= 2000,
        }[self.kind](value)
        return None if ok else f"not {self.allowed()}"


# -- the paper's items (appendix, verbatim) -------------------------------------------------

_SATISFIED = ("Not at all satisfied", "Slightly satisfied", "Moderately satisfied", "Very satisfied",
              "Extremely satisfied")
_SUCCESSFUL = ("Not at all successful", "Slightly successful", "Moderately successful", "Very successful",
               "Extremely successful")

PAPER_POST_METHOD = (
    Item(id="engagement_tracking", kind="rating", anchors=_SUCCESSFUL,
         prompt="For the last method, how successful was it for keeping you engaged at your desired engagement level?"),
    Item(id="workload_acceptable", kind="yes_no",
         prompt="For the last method, is the workload you felt during the task acceptable?"),
    Item(id="task_success", kind="rating", anchors=_SATISFIED,
         prompt="For the last method, how satisfied are you with how successfully the robot completed the task?"),
    Item(id="interaction_satisfaction", kind="rating", anchors=_SATISFIED,
         prompt="For the last method, how satisfied are you with how the robot interacted with you?"),
    Item(id="agency_satisfaction", kind="rating", anchors=_SATISFIED,
         prompt="For the last method, how satisfied are you with how in control/agency you felt during the task?"),
)

PAPER_POST_STUDY = (
    Item(id="preferred", kind="choice", options=("{conditions}",),
         prompt="Which method did you prefer?", note="The methods are named in the order you tried them."),
    Item(id="comments", kind="text", required=False,
         prompt="Anything else you would like to tell us about the two methods?",
         note="You can skip this. Your helper can type for you."),
)

# -- NASA-TLX (Hart & Staveland 1988; the NASA TLX manual's rating-scale definitions) ---------

TLX_SCALES = (
    ("mental_demand", "Mental Demand", "How mentally demanding was the task?", ("Very low", "Very high")),
    ("physical_demand", "Physical Demand", "How physically demanding was the task?", ("Very low", "Very high")),
    ("temporal_demand", "Temporal Demand", "How hurried or rushed was the pace of the task?", ("Very low", "Very high")),
    ("performance", "Performance",
     "How successful were you in accomplishing what you were asked to do?", ("Perfect", "Failure")),
    ("effort", "Effort",
     "How hard did you have to work to accomplish your level of performance?", ("Very low", "Very high")),
    ("frustration", "Frustration",
     "How insecure, discouraged, irritated, stressed, and annoyed were you?", ("Very low", "Very high")),
)
_TLX_IDS = tuple(s[0] for s in TLX_SCALES)
TLX_TITLES = {s[0]: s[1] for s in TLX_SCALES}
"""Each NASA-TLX subscale's title by its id (``mental_demand`` → ``Mental Demand``)."""


def tlx_pairs() -> list[tuple[str, str]]:
    """The 15 pairs of subscales of the weighting step, in a fixed order."""
    return list(combinations(_TLX_IDS, 2))


def _tlx_ratings() -> tuple[Item, ...]:
    return tuple(Item(id=f"tlx_{sid}", kind="scale21", prompt=f"{title}: {question}", anchors=anchors)
                 for sid, title, question, anchors in TLX_SCALES)


def _tlx_comparisons() -> tuple[Item, ...]:
    return tuple(Item(id=f"tlx_pair_{a}__{b}", kind="choice", options=(TLX_TITLES[a], TLX_TITLES[b]),
                      prompt="Which of the two contributed more to your workload in this task?")
                 for a, b in tlx_pairs())


def score_tlx_raw(ratings: Mapping[str, float]) -> float:
    """Raw TLX: the mean of the six subscale ratings (0–100). ``ratings`` by subscale id
    (``mental_demand``, …); every one must be there."""
    missing = [s for s in _TLX_IDS if s not in ratings]
    if missing:
        raise ValueError(f"NASA-TLX: ratings missing for {missing}")
    return sum(float(ratings[s]) for s in _TLX_IDS) / 6.0


def tlx_weights(choices: Mapping[tuple[str, str], str]) -> dict[str, int]:
    """Weight of each subscale: how many of the 15 comparisons chose it. ``choices[(a, b)]``
    is ``a`` or ``b`` (subscale ids)."""
    weights = dict.fromkeys(_TLX_IDS, 0)
    for pair in tlx_pairs():
        chosen = choices.get(pair)
        if chosen not in pair:
            raise ValueError(f"NASA-TLX: comparison {pair} needs one of them, got {chosen!r}")
        weights[chosen] += 1
    return weights


def score_tlx_weighted(ratings: Mapping[str, float], choices: Mapping[tuple[str, str], str]) -> float:
    """Weighted TLX: Σ weight · rating / 15 (0–100)."""
    score_tlx_raw(ratings)  # every rating present
    weights = tlx_weights(choices)
    return sum(weights[s] * float(ratings[s]) for s in _TLX_IDS) / 15.0


# -- SUS (Brooke 1996) --------------------------------------------------------------------

_AGREE = ("Strongly disagree", "Disagree", "Neither agree nor disagree", "Agree", "Strongly agree")
SUS_ITEMS = (
    "I think that I would like to use this system frequently.",
    "I found the system unnecessarily complex.",
    "I thought the system was easy to use.",
    "I think that I would need the support of a technical person to be able to use this system.",
    "I found the various functions in this system were well integrated.",
    "I thought there was too much inconsistency in this system.",
    "I would imagine that most people would learn to use this system very quickly.",
    "I found the system very cumbersome to use.",
    "I felt very confident using the system.",
    "I needed to learn a lot of things before I could get going with this system.",
)


def score_sus(responses: list[int] | tuple[int, ...]) -> float:
    """SUS score of ten 1–5 responses, in item order: 2.5 · (Σ_odd (x − 1) + Σ_even (5 − x))."""
    if len(responses) != 10 or any(type(x) is not int or not 1 <= x <= 5 for x in responses):
        raise ValueError(f"SUS takes ten whole numbers 1 to 5, got {list(responses)}")
    total = sum((x - 1) if i % 2 == 0 else (5 - x) for i, x in enumerate(responses))
    return 2.5 * total


INSTRUMENTS: dict[str, tuple[Item, ...]] = {
    "paper_post_method": PAPER_POST_METHOD,
    "paper_post_study": PAPER_POST_STUDY,
    "nasa_tlx_raw": _tlx_ratings(),
    "nasa_tlx_weighted": _tlx_ratings() + _tlx_comparisons(),
    "sus": tuple(Item(id=f"sus_{i + 1}", kind="rating", prompt=text, anchors=_AGREE) for i, text in enumerate(SUS_ITEMS)),
}


def instrument_items(name: str, conditions: list[str] | None = None) -> tuple[Item, ...]:
    """The items of instrument ``name``, ``{conditions}`` in choice options replaced by the
    given condition names."""
    if name not in INSTRUMENTS:
        raise KeyError(name)
    return INSTRUMENTS[name] if conditions is None else expand_conditions(INSTRUMENTS[name], conditions)


def expand_conditions(items: tuple[Item, ...] | list[Item], conditions: list[str]) -> tuple[Item, ...]:
    """``items`` with the option ``{conditions}`` of a choice replaced by the condition names."""
    out = []
    for item in items:
        if "{conditions}" in item.options:
            expanded: list[str] = []
            for option in item.options:
                expanded.extend(conditions if option == "{conditions}" else [option])
            item = item.model_copy(update={"options": tuple(expanded)})
        out.append(item)
    return tuple(out)


SCORES: dict[str, tuple[str, ...]] = {
    "nasa_tlx_raw": ("tlx_raw",),
    "nasa_tlx_weighted": ("tlx_raw", "tlx_weighted"),
    "sus": ("sus",),
}
"""The scores each scored instrument gives (:func:`score_instrument`'s keys): NASA-TLX 0–100
(higher: more workload), SUS 0–100 (higher: more usable)."""


def score_instrument(name: str, answers: Mapping[str, Any]) -> dict[str, float]:
    """The instrument's scores from the answers by item id (empty when it has no score or an
    answer is missing): ``{"tlx_raw": …}``, ``{"tlx_weighted": …, "tlx_raw": …}``, ``{"sus": …}``."""
    try:
        if name == "nasa_tlx_raw":
            return {"tlx_raw": score_tlx_raw({s: answers[f"tlx_{s}"] for s in _TLX_IDS})}
        if name == "nasa_tlx_weighted":
            ratings = {s: answers[f"tlx_{s}"] for s in _TLX_IDS}
            by_title = {v: k for k, v in TLX_TITLES.items()}
            choices = {(a, b): by_title.get(answers[f"tlx_pair_{a}__{b}"]) for a, b in tlx_pairs()}
            return {"tlx_raw": score_tlx_raw(ratings), "tlx_weighted": score_tlx_weighted(ratings, choices)}
        if name == "sus":
            return {"sus": score_sus([answers[f"sus_{i}"] for i in range(1, 11)])}
    except (KeyError, TypeError, ValueError):
        return {}
    return {}
