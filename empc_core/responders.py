"""Built-in responders: the simulated user (the default) and a terminal prompt."""

from __future__ import annotations

import sys
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .domain import Answer, QueryRequest

__all__ = ["SimulatedUserOptions", "SimulatedUser", "TerminalResponder"]


class SimulatedUserOptions(BaseModel):
    """How the simulated persona answers; its targets (``g_des``, ``τ_w``, ``K(q)``) are the
    run's ``user`` section."""

    model_config = ConfigDict(extra="forbid")

    choice_error: float = Field(0.0, ge=0, le=1, description="probability of a wrong multiple-choice or yes/no answer")
    point_noise_px: float = Field(0.0, ge=0, description="std of the Gaussian noise on drawn points [px]")
    angle_noise_rad: float = Field(0.0, ge=0, description="std of the noise on drawn angles [rad]")
    response_time_s: float = Field(5.0, ge=0, description="mean response time [s] (log-normal)")
    response_time_sigma: float = Field(0.3, ge=0, description="log-normal sigma of the response time")
    seed: int = Field(0, description="seed of the persona's own randomness")


class SimulatedUser:
    """Answers from the request's ground truth (``QueryRequest.truth``) with configurable noise.

    Truth formats: a string for ``choice`` (the correct option), a bool for ``yes_no``, and for
    ``points`` a dict with ``points`` (list of [x, y] px) and optionally ``angle`` [rad]."""

    source = "simulated_user"
    needs_truth = True  # the session refuses a query without QueryRequest.truth, naming the domain

    def __init__(self, options: SimulatedUserOptions):
        self.options = options
        self.rng = np.random.default_rng(options.seed)

    def reset(self, seed: int) -> None:
        """Start a run: the persona's draws depend on its own seed and the run's."""
        self.rng = np.random.default_rng([self.options.seed, seed])

    def ask(self, request: QueryRequest) -> Answer:
        o = self.options
        truth = request.truth
        kind = request.query.answer_kind
        value: Any = truth
        correct: bool | None = None if truth is None else True
        if kind == "choice" and truth is not None and request.options:
            if self.rng.random() < o.choice_error and len(request.options) > 1:
                value = str(self.rng.choice([x for x in request.options if x != truth]))
                correct = False
        elif kind == "yes_no" and truth is not None:
            if self.rng.random() < o.choice_error:
                value, correct = (not bool(truth)), False
        elif kind == "points" and isinstance(truth, dict):
            pts = np.asarray(truth.get("points", []), dtype=float)
            value = {"points": (pts + self.rng.normal(0.0, o.point_noise_px, pts.shape)).tolist()}
            if "angle" in truth:
                value["angle"] = float(truth["angle"] + self.rng.normal(0.0, o.angle_noise_rad))
            correct = None if (o.point_noise_px or o.angle_noise_rad) else True
        rt = float(o.response_time_s * np.exp(self.rng.normal(0.0, o.response_time_sigma)))
        return Answer(request.query.name, value, self.source, response_time_s=rt, correct=correct)


class TerminalResponder:
    """Asks on the terminal: options by number, yes/no, or points as ``x,y x,y [angle]``."""

    source = "terminal"

    def __init__(self, options: Any = None, stdin=None, stdout=None):
        self.stdin = stdin or sys.stdin
        self.stdout = stdout or sys.stdout

    def ask(self, request: QueryRequest) -> Answer | None:
        print(f"\n[{request.query.name}] {request.prompt}", file=self.stdout)
        if request.options:
            for i, opt in enumerate(request.options, 1):
                print(f"  {i}. {opt}", file=self.stdout)
        line = self.stdin.readline()
        if not line:
            return None
        text = line.strip()
        kind = request.query.answer_kind
        if kind == "choice" and request.options:
            try:
                value: Any = request.options[int(text) - 1]
            except (ValueError, IndexError):
                value = text
        elif kind == "yes_no":
            value = text.lower() in ("y", "yes", "1", "true")
        else:
            parts = text.split()
            pts = [[float(v) for v in p.split(",")] for p in parts if "," in p]
            value = {"points": pts}
            rest = [p for p in parts if "," not in p]
            if rest:
                value["angle"] = float(rest[0])
        correct = None if request.truth is None or kind == "points" else value == request.truth
        return Answer(request.query.name, value, self.source, correct=correct)
