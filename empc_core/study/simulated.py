"""Simulated participants: a test harness and a power-analysis tool, not a claim about people.

A simulated participant has *true* parameters drawn from the study's population
(``simulated`` in the study file, uniform ranges): query impacts ``K(q)``, desired engagement
``g_des`` and workload limit ``τ_w``; ``λ_g`` and ``g_0`` are the run's. Its calibration
answers are the truth plus N(0, ``calibration_noise``), clipped to [0, 1] and rounded to the
item's step, so E-MPC plans with a noisy calibration, as with a person.

During a run it answers queries as the run's ``simulated_user`` responder does. Its
*experienced* engagement is eq. 1 replayed over the queries it answered with its true
``K(q)``; its experienced workload is the run's ``w_t`` (the same workload model). After each
condition it answers every item from one number ``x ∈ [0, 1]`` (documented in
``docs/study.md``):

* engagement tracking: ``x = 1 − RMS(g_t − g_des)`` (true ``g_t`` and ``g_des``);
* task success: the share of steps that succeeded;
* interaction satisfaction: mean over steps of ``1 − |g_t − g_des|``, 0 where
  ``w_t > τ_w`` or the step failed (the paper's Satisfaction, with the true values);
* agency: ``1 − |share of steps with a question answered − g_des|``;
* any other rating: the interaction satisfaction.

A 1–5 rating is ``round(1 + 4x + b + ε)`` clipped to 1–5, with the participant's offset
``b ~ N(0, person_bias)`` and ``ε ~ N(0, rating_noise)``. The yes/no workload question is
"yes" when the share of steps over the true ``τ_w`` is at most ``workload_slack``. NASA-TLX
subscales are ``5·round(20·(mean w_t / τ_w) / 2 + ε/4)`` clipped to 0–100 (Performance from
the failures), the pairwise choice the higher-rated subscale; SUS items follow ``x`` (odd
items up, even items down). The preferred method is the one with the higher mean rating (a
coin decides a tie). Comments are left empty.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ..models import EngagementParams, OpenLoopEngagement
from .instruments import TLX_TITLES, Item
from .schema import Population
from ..events import ANSWER, STEP_END

__all__ = ["SimulatedParticipant", "Experience", "experience_from_events", "KeyedAnswers"]


@dataclass(frozen=True)
class Experience:
    """What a simulated participant lived through in one condition, per step (shape (T,))."""

    engagement: np.ndarray
    workload: np.ndarray
    success: np.ndarray
    asked: np.ndarray  # True where a query was answered at the step


def experience_from_events(events: Sequence[dict[str, Any]], impacts: dict[str, float],
                           params: EngagementParams) -> Experience:
    """Eq. 1 replayed over the answered queries of a run's events with the true ``impacts``."""
    ends = {}
    for e in events:
        if e.get("event") == STEP_END.name:
            ends[int(e["t"])] = e
    answered: dict[int, list[str]] = {}
    for e in events:
        if e.get("event") == ANSWER.name and e.get("answered"):
            answered.setdefault(int(e["t"]), []).append(str(e["query"]))
    model = OpenLoopEngagement(params)
    g, w, ok, asked = [], [], [], []
    for t in sorted(ends):
        for name in answered.get(t, []):
            model.observe(t, impacts.get(name, 0.0))
        g.append(model.value(t))
        w.append(float(ends[t]["workload"]))
        ok.append(bool(ends[t]["success"]))
        asked.append(bool(answered.get(t)))
    return Experience(np.array(g), np.array(w), np.array(ok), np.array(asked))


class SimulatedParticipant:
    """Participant number ``index`` of a simulated population (its own seeded randomness)."""

    def __init__(self, population: Population, index: int, query_names: Sequence[str]):
        self.population = population
        self.rng = np.random.default_rng([population.seed, index])
        self.impacts = {q: float(self.rng.uniform(*population.impacts.get(q, (0.5, 0.5)))) for q in query_names}
        self.g_des = float(self.rng.uniform(*population.g_des))
        self.tau_w = float(self.rng.uniform(*population.tau_w))
        self.bias = float(self.rng.normal(0.0, population.person_bias))
        self._key = [population.seed, index]

    def reseed(self, key: str) -> None:
        """Draw the next answer's noise from a stream of its own (keyed by ``key``, e.g. the
        part and the item), so an answer does not depend on how many came before it."""
        import zlib

        self.rng = np.random.default_rng([*self._key, zlib.crc32(key.encode("utf-8"))])

    def truth(self, maps_to: str) -> float:
        if maps_to == "g_des":
            return self.g_des
        if maps_to == "tau_w":
            return self.tau_w
        return self.impacts.get(maps_to.split(".", 1)[1], 0.5)

    def calibrate(self, item: Item, maps_to: str) -> int:
        """A 0–100 answer: the truth with noise, on the item's step."""
        value = np.clip(self.truth(maps_to) + self.rng.normal(0.0, self.population.calibration_noise), 0.0, 1.0)
        return int(round(value * 100 / item.step) * item.step)

    # -- after a condition ---------------------------------------------------------------

    def _x(self, item_id: str, exp: Experience) -> float:
        g, w, ok = exp.engagement, exp.workload, exp.success
        if item_id == "engagement_tracking":
            return float(1.0 - np.sqrt(np.mean((g - self.g_des) ** 2)))
        if item_id == "task_success":
            return float(np.mean(ok))
        if item_id == "agency_satisfaction":
            return float(1.0 - abs(np.mean(exp.asked) - self.g_des))
        per_step = np.where((w <= self.tau_w + 1e-9) & ok, 1.0 - np.abs(g - self.g_des), 0.0)
        return float(np.mean(per_step))

    def _rating(self, x: float) -> int:
        noisy = 1.0 + 4.0 * x + self.bias + self.rng.normal(0.0, self.population.rating_noise)
        return int(np.clip(round(noisy), 1, 5))

    def rate(self, item: Item, exp: Experience) -> Any:
        """The answer to ``item`` after a condition lived as ``exp``."""
        if item.kind == "yes_no":
            over = float(np.mean(exp.workload > self.tau_w + 1e-9))
            return bool(over <= self.population.workload_slack)
        if item.kind == "rating":
            x = self._x(item.id, exp)
            if item.id.startswith("sus_") and int(item.id[4:]) % 2 == 0:
                x = 1.0 - x  # SUS's even items are worded negatively
            return self._rating(x)
        if item.kind == "scale21":
            if item.id == "tlx_performance":
                load = 1.0 - float(np.mean(exp.success))
            else:
                load = float(np.mean(exp.workload)) / max(self.tau_w, 1e-6) / 2.0
            noisy = load + self.rng.normal(0.0, self.population.rating_noise / 4.0)
            return int(np.clip(round(20.0 * noisy), 0, 20) * 5)
        if item.kind == "level":
            return int(round(self._x(item.id, exp) * 100 / item.step) * item.step)
        if item.kind == "choice":
            return item.options[0]
        return None

    def tlx_choice(self, item: Item, ratings: dict[str, int]) -> str:
        """A pairwise TLX comparison: the subscale rated higher (the first on a tie)."""
        a, b = item.options
        by_title = {title: f"tlx_{sid}" for sid, title in TLX_TITLES.items()}
        return b if ratings.get(by_title[b], 0) > ratings.get(by_title[a], 0) else a

    def prefer(self, means: dict[str, float]) -> str:
        """The condition with the higher mean rating; a coin on a tie."""
        best = max(means.values())
        tied = sorted(name for name, m in means.items() if m == best)
        return tied[int(self.rng.integers(len(tied)))]


class KeyedAnswers:
    """A simulated responder whose every answer draws its noise from a stream keyed by (the
    run's seed, the step, the attempt, the query type), so that a run resumed after a crash
    answers its remaining queries exactly as the uninterrupted run would have. Every other
    attribute is the wrapped responder's."""

    def __init__(self, inner: Any):
        self.inner = inner
        self._seed = 0

    def reset(self, seed: int) -> None:
        self._seed = int(seed)
        reset = getattr(self.inner, "reset", None)
        if reset is not None:
            reset(seed)

    def ask(self, request: Any) -> Any:
        import zlib

        key = [self._seed, int(request.step.index), int(request.attempt), zlib.crc32(request.query.name.encode())]
        for name in ("rng", "signal_rng"):
            if hasattr(self.inner, name):
                setattr(self.inner, name, np.random.default_rng(key + [len(name)]))
        return self.inner.ask(request)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)
