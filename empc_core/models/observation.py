"""The observation model: what a person's answers say about their engagement ``g`` ∈ [0, 1].

These are *assumptions* (``docs/model.md``), the same for the simulated user, who draws from
them, and the particle filter, which weighs particles with them. For a query ``q`` met at
engagement ``g`` (the engagement before the query's own impulse):

* response time [s]: log-normal, median ``t0(q)·exp(−ln 2·g)``, log-sd ``σ_rt``
  (``t0`` = 12 s for a hard query, 4 s for an easy one);
* correctness of a choice (multiple choice, yes/no) answer: ``guess + (1 − guess − slip)·g``,
  ``guess = 1/options``; of a drawing: within tolerance with probability ``0.5 + 0.45·g``;
* a missed answer (a lapse, only where ``on_timeout: proceed`` lets an engagement-only
  question lapse): probability ``0.3·(1 − g)²``;
* a self-report every ``k`` steps: ``clip(g_t + N(0, 0.1²), 0, 1)`` of the engagement at the
  end of the step;
* where the person looks (``gaze``, off by default): of a step's ``n`` camera frames with a face,
  ``k`` are on a task target (robot, plate, tablet), ``k ~ Binomial(n, p_on(g))`` with
  ``p_on(g) = p_dev + (p_close − p_dev)·exp(−½·((g − g_des)/w)²)`` (defaults from the paper's
  gaze table: ``p_close`` = 1 − 0.1479, ``p_dev`` = 1 − 0.1818, ``w`` = 0.3, its threshold); the
  filter tempers it to at most ``gaze_frames_max`` frames a step, as successive frames are not
  independent. The paper shows only that association, across participants: that it holds
  within a person, step by step, is the assumption.

Every function is vectorised over ``g`` (any shape) and returns that shape.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

__all__ = ["ObservationOptions", "median_response_time", "p_correct", "p_lapse", "p_on_target",
           "log_lik_response_time", "log_lik_correct", "log_lik_lapse", "log_lik_report", "log_lik_gaze"]

_LN2 = math.log(2.0)


class ObservationOptions(BaseModel):
    """Parameters of the observation model; the defaults are the robustness study's assumptions (docs/model.md)."""

    model_config = ConfigDict(extra="forbid")

    t0_hard_s: float = Field(12.0, gt=0, description="t0(q) of a hard query: median response time at g = 0 [s]")
    t0_easy_s: float = Field(4.0, gt=0, description="t0(q) of an easy query [s]")
    hard_q_rd: float = Field(2.0, ge=0, description="a query with response difficulty q_rd >= this is hard")
    response_time_log_sd: float = Field(0.5, gt=0, description="σ_rt, log-sd of the response time")
    slip: float = Field(0.05, ge=0, lt=1, description="P(wrong) of a fully engaged person's choice answer")
    draw_base: float = Field(0.5, ge=0, le=1, description="P(a drawing within tolerance) at g = 0")
    draw_gain: float = Field(0.45, ge=0, le=1, description="added P(within tolerance) per unit of g")
    lapse_scale: float = Field(0.3, ge=0, le=1, description="P(lapse) = lapse_scale·(1 − g)²")
    on_timeout: Literal["wait", "proceed"] = Field(
        "proceed", description="proceed: an engagement-only question may lapse (as the tablet's on_timeout)")
    report_every: int = Field(0, ge=0, description="k: a self-report of g at the end of every k-th step (0: none)")
    report_sd: float = Field(0.1, gt=0, description="sd of the self-report's noise")
    gaze: bool = Field(False, description="weigh by where the person looks (the share of a step's frames on a task "
                                         "target); off by default")
    gaze_on_close: float = Field(0.8521, gt=0, lt=1, description="p_close: P(a frame on a target) at g = g_des "
                                                                 "(the paper: 1 - 14.79 % no hit)")
    gaze_on_deviated: float = Field(0.8182, gt=0, lt=1, description="p_dev: P(a frame on a target) far from g_des "
                                                                    "(the paper: 1 - 18.18 % no hit)")
    gaze_width: float = Field(0.3, gt=0, le=1, description="w: the deviation |g - g_des| at which p_on has fallen "
                                                           "to exp(-1/2) of the way (the paper's threshold)")
    gaze_frames: int = Field(30, ge=1, le=10_000, description="frames with a face a simulated user shows a step")
    gaze_frames_max: int = Field(10, ge=1, le=10_000, description="the filter counts at most this many frames a "
                                                                  "step (frames are not independent)")

    def t0(self, q_rd: float) -> float:
        """``t0(q)`` [s] of a query with response difficulty ``q_rd``."""
        return self.t0_hard_s if q_rd >= self.hard_q_rd else self.t0_easy_s


def median_response_time(t0: float, g):
    """``t0·exp(−ln 2·g)`` [s]: halves from ``g = 0`` to ``g = 1``."""
    return t0 * np.exp(-_LN2 * np.asarray(g, dtype=float))


def p_correct(kind: str, n_options: int | None, g, o: ObservationOptions):
    """P(a correct answer | g): ``guess + (1 − guess − slip)·g`` for choice/yes_no
    (``guess = 1/n_options``, 1/2 for yes/no), ``draw_base + draw_gain·g`` for points."""
    g = np.asarray(g, dtype=float)
    if kind == "points":
        return np.clip(o.draw_base + o.draw_gain * g, 0.0, 1.0)
    n = 2 if kind == "yes_no" or not n_options else max(1, int(n_options))
    guess = 1.0 / n
    return np.clip(guess + (1.0 - guess - o.slip) * g, 0.0, 1.0)


def p_lapse(g, o: ObservationOptions):
    """P(no answer | g) = ``lapse_scale·(1 − g)²``."""
    return o.lapse_scale * (1.0 - np.asarray(g, dtype=float)) ** 2


def log_lik_response_time(t_s: float, t0: float, g, o: ObservationOptions):
    """log p(response time ``t_s`` | g), up to a constant in ``g`` (the log-normal's ``−ln t``)."""
    z = (math.log(max(t_s, 1e-6)) - (math.log(t0) - _LN2 * np.asarray(g, dtype=float))) / o.response_time_log_sd
    return -0.5 * z * z


def log_lik_correct(correct: bool, kind: str, n_options: int | None, g, o: ObservationOptions):
    """log P(the answer's correctness | g)."""
    p = np.clip(p_correct(kind, n_options, g, o), 1e-9, 1 - 1e-9)
    return np.log(p) if correct else np.log1p(-p)


def log_lik_lapse(lapsed: bool, g, o: ObservationOptions):
    """log P(lapsed or answered | g) of a question that could lapse."""
    p = np.clip(p_lapse(g, o), 1e-9, 1 - 1e-9)
    return np.log(p) if lapsed else np.log1p(-p)


def log_lik_report(y: float, g, o: ObservationOptions):
    """log p(self-report ``y`` | g) of ``clip(g + N(0, sd²), 0, 1)``: the density inside (0, 1),
    the clipped mass at 0 or 1."""
    g = np.asarray(g, dtype=float)
    sd = o.report_sd
    if y <= 0.0:
        return np.log(np.maximum(_norm_cdf((0.0 - g) / sd), 1e-300))
    if y >= 1.0:
        return np.log(np.maximum(1.0 - _norm_cdf((1.0 - g) / sd), 1e-300))
    z = (y - g) / sd
    return -0.5 * z * z


def p_on_target(g, g_des: float, o: ObservationOptions):
    """P(a frame on a task target | g, g_des) (module docstring)."""
    g = np.asarray(g, dtype=float)
    bump = np.exp(-0.5 * ((g - float(g_des)) / o.gaze_width) ** 2)
    return o.gaze_on_deviated + (o.gaze_on_close - o.gaze_on_deviated) * bump


def log_lik_gaze(on_target: int, frames: int, g, g_des: float, o: ObservationOptions):
    """log P(``on_target`` of ``frames`` frames on a target | g), tempered: the counts scaled to
    at most ``gaze_frames_max`` frames (up to a constant in ``g``)."""
    if frames <= 0:
        return np.zeros_like(np.asarray(g, dtype=float))
    scale = min(1.0, o.gaze_frames_max / frames)
    p = np.clip(p_on_target(g, g_des, o), 1e-9, 1 - 1e-9)
    return scale * (on_target * np.log(p) + (frames - on_target) * np.log1p(-p))


def _norm_cdf(z):
    from scipy.special import ndtr

    return ndtr(z)
