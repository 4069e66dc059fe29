"""Built-in responders: the simulated user (the default) and a terminal prompt."""

from __future__ import annotations

import sys
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from .capabilities import ResponderBase
from .domain import Answer, NoAnswer, QueryRequest, QuerySet
from .models import EngagementParams
from .models.observation import ObservationOptions, median_response_time, p_correct, p_lapse
from .models.true_user import TrueEngagement

__all__ = ["TrueUserOptions", "SimulatedUserOptions", "SimulatedUser", "TerminalResponder"]


class TrueUserOptions(BaseModel):
    """The simulated person's true engagement parameters, relative to the run's calibration:
    ``λ_g = lambda_g_factor·λ_g^cal``, ``K(q) = clip(impact_factor·K^cal(q), 0, 1)``, and ``g_0``
    (the run's ``engagement.g0`` unless given, or drawn per run from U(g0_range)).

    With ``person_spread = σ > 0`` the person is not their calibration: their own factors are
    drawn once per person, ``λ_g`` times ``exp(σ·z_0 − σ²/2)`` and each query's ``K(q)`` times
    ``exp(σ·z_j − σ²/2)`` (``z ~ N(0, I)``, mean-one log-normal factors: calibrated on average),
    on top of the factors above, ``K`` clipped to [0, 1]. The draw is seeded by the persona's
    seed and the person (:attr:`SimulatedUser.person`, ``person`` here, else the run's seed), so
    the same person meets every method and every session. ``0`` (the default): no draw at all."""

    model_config = ConfigDict(extra="forbid")

    lambda_g_factor: float = Field(1.0, gt=0, description="true λ_g over the calibrated λ_g")
    impact_factor: float = Field(1.0, ge=0, description="true K(q) over the calibrated K(q), clipped to [0, 1]")
    g0: float | None = Field(None, ge=0, le=1, description="true g_0 (default: the run's engagement.g0)")
    g0_range: tuple[float, float] | None = Field(
        None, description="[lo, hi] within [0, 1], lo <= hi: the true g_0 drawn per run from U(lo, hi) on a stream "
                          "of its own")
    person_spread: float = Field(0.0, ge=0, le=2, description="log-sd σ of the person's own factors on λ_g and "
                                                               "every K(q) (mean one); 0: the person is the factors")
    person: int | None = Field(None, ge=0, description="the person's seed for person_spread (default: the run's)")

    @field_validator("g0_range")
    @classmethod
    def _a_range_of_engagement(cls, value: tuple[float, float] | None) -> tuple[float, float] | None:
        if value is not None and not 0.0 <= value[0] <= value[1] <= 1.0:
            raise ValueError("must be [lo, hi] with 0 <= lo <= hi <= 1 (an engagement range)")
        return value


class SimulatedUserOptions(BaseModel):
    """How the simulated persona answers; its targets (``g_des``, ``τ_w``, ``K(q)``) are the
    run's ``user`` section."""

    model_config = ConfigDict(extra="forbid")

    choice_error: float = Field(0.0, ge=0, le=1, description="probability of a wrong multiple-choice or yes/no answer")
    point_noise_px: float = Field(0.0, ge=0, description="std of the Gaussian noise on drawn points [px]")
    angle_noise_rad: float = Field(0.0, ge=0, description="std of the noise on drawn angles [rad]")
    response_time_s: float = Field(5.0, ge=0, description="mean response time [s] (log-normal)")
    response_time_sigma: float = Field(0.3, ge=0, description="log-normal sigma of the response time")
    seed: int = Field(0, ge=0, description="seed of the persona's own randomness (a whole number >= 0)")
    true_user: TrueUserOptions = Field(default_factory=TrueUserOptions,
                                       description="the person's true λ_g, K(q), g_0 against the calibration")
    signals: ObservationOptions | None = Field(
        None, description="engagement-dependent response times, correctness, lapses and self-reports "
                          "(docs/model.md); null: the answers of choice_error and response_time_s alone")


#: The PCG64 state ``np.random.default_rng(list(entropy))`` starts from, by entropy (seeding
#: through ``SeedSequence`` costs about 10 µs, twice per run); emptied when it reaches 4096.
_SEEDED: dict[tuple[int, ...], dict] = {}


def _seeded(gen: Any, entropy: tuple[int, ...]) -> np.random.Generator:
    """A generator in the state of ``np.random.default_rng(list(entropy))``: ``gen`` itself
    re-positioned when it is a PCG64 generator and the state is known, else a new one."""
    state = _SEEDED.get(entropy) if all(type(e) is int for e in entropy) else None
    if state is not None and type(gen) is np.random.Generator and type(gen.bit_generator) is np.random.PCG64:
        gen.bit_generator.state = state
        return gen
    fresh = np.random.default_rng(list(entropy))
    if state is None and all(type(e) is int for e in entropy):
        if len(_SEEDED) >= 4096:
            _SEEDED.clear()
        _SEEDED[entropy] = fresh.bit_generator.state
    return fresh


class SimulatedUser(ResponderBase):
    """Answers from the request's ground truth (``QueryRequest.truth``) with configurable noise.

    Truth formats: a string for ``choice`` (the correct option), a bool for ``yes_no``, and for
    ``points`` a dict with ``points`` (list of [x, y] px) and optionally ``angle`` [rad]. An
    explanation (form ``"explanation"``) is heard at once: an answer with value None, no draw.

    The person's true engagement (:class:`~empc_core.models.true_user.TrueEngagement`) starts
    with every run (:meth:`true_engagement`, called by the session). With ``signals`` the answers
    depend on it by the observation model (``empc_core/models/observation.py``); those draws come
    from a stream of their own, so the persona's other draws are those of a run without."""

    source = "simulated_user"
    needs_truth = True  # the session refuses a query without QueryRequest.truth, naming the domain
    simulated = True  # true_engagement is the simulated person's (the true_state estimator reads it)

    def __init__(self, options: SimulatedUserOptions):
        self.options = options
        self.rng = np.random.default_rng(options.seed)
        self.signal_rng = np.random.default_rng([options.seed, 0, 1])
        self.gaze_rng = np.random.default_rng([options.seed, 0, 2])  # its own: the other signals stay as they were
        self.truth: TrueEngagement | None = None
        self._run_seed = 0
        #: Who the simulated person is, for ``true_user.person_spread``: the seed of their own
        #: factors (``None``: the run's seed). ``empc robustness`` sets it to the rollout, so a
        #: person keeps their factors over consecutive sessions.
        self.person: int | None = options.true_user.person

    def reset(self, seed: int) -> None:
        """Start a run: the persona's draws depend on its own seed and the run's."""
        self.rng = _seeded(self.rng, (self.options.seed, seed))
        self.signal_rng = _seeded(self.signal_rng, (self.options.seed, seed, 1))
        self.gaze_rng = _seeded(self.gaze_rng, (self.options.seed, seed, 2))
        self._run_seed = seed

    def true_engagement(self, calibrated: EngagementParams, queries: QuerySet) -> TrueEngagement:
        """The person's true engagement for this run, from the calibration (``calibrated`` and the
        queries' calibrated ``K(q)``) and :class:`TrueUserOptions`; kept for the answers."""
        tu = self.options.true_user
        g0 = calibrated.g0 if tu.g0 is None else tu.g0
        if tu.g0_range is not None:
            lo, hi = tu.g0_range
            g0 = float(np.random.default_rng([self.options.seed, self._run_seed, 2]).uniform(lo, hi))
        lam = calibrated.lambda_g if tu.lambda_g_factor == 1.0 else calibrated.lambda_g * tu.lambda_g_factor
        impacts = {q.name: (q.impact if tu.impact_factor == 1.0 else min(1.0, max(0.0, q.impact * tu.impact_factor)))
                   for q in queries}
        if tu.person_spread > 0:
            lam_f, k_f = self.person_factors(len(impacts))
            lam = lam * lam_f
            impacts = {name: min(1.0, max(0.0, k * f)) for (name, k), f in zip(impacts.items(), k_f)}
        params = EngagementParams(lam, calibrated.seconds_per_step, g0)
        self.truth = TrueEngagement(params, impacts)
        return self.truth

    def person_factors(self, n_queries: int) -> tuple[float, np.ndarray]:
        """The person's own factors on ``λ_g`` and on each of ``n_queries`` ``K(q)`` (in the
        queries' order), mean-one log-normal with log-sd ``person_spread``, from a stream of
        their own (the persona's seed, the person, 3)."""
        sigma = self.options.true_user.person_spread
        who = self._run_seed if self.person is None else self.person
        z = np.random.default_rng([self.options.seed, int(who), 3]).standard_normal(1 + n_queries)
        f = np.exp(sigma * z - sigma**2 / 2)
        return float(f[0]), f[1:]

    def self_report(self, t: int) -> float | None:
        """At the end of step ``t``: every ``signals.report_every`` steps, ``clip(g_t + N(0, sd²), 0, 1)``."""
        o = self.options.signals
        if o is None or not o.report_every or self.truth is None or t % o.report_every:
            return None
        return float(np.clip(self.truth.value(t) + self.signal_rng.normal(0.0, o.report_sd), 0.0, 1.0))

    def gaze_share(self, t: int, g_des: float) -> tuple[int, int] | None:
        """At the end of step ``t`` with ``signals.gaze``: (frames on a task target, frames) of
        ``signals.gaze_frames`` frames, ``Binomial(n, p_on(g_t))`` (the observation model)."""
        o = self.options.signals
        if o is None or not o.gaze or self.truth is None:
            return None
        from .models.observation import p_on_target

        n = o.gaze_frames
        return int(self.gaze_rng.binomial(n, float(p_on_target(self.truth.value(t), g_des, o)))), n

    def ask(self, request: QueryRequest) -> Answer | NoAnswer:
        o = self.options
        if not request.query.asks:  # an explanation: heard, nothing to answer, nothing drawn
            return Answer(request.query.name, None, self.source, response_time_s=0.0)
        if o.signals is not None and self.truth is not None:
            return self._ask_with_signals(request, o.signals)
        truth = request.truth
        kind = request.query.form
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

    def _ask_with_signals(self, request: QueryRequest, s: ObservationOptions) -> Answer | NoAnswer:
        """The observation model's answer at the engagement ``g`` the query meets (before its impulse)."""
        rng = self.signal_rng
        query = request.query
        g = self.truth.value(request.step.index)
        if s.on_timeout == "proceed" and not query.is_task_assistive(request.step.skill):
            if rng.random() < float(p_lapse(g, s)):
                return NoAnswer("lapse: the simulated user did not answer (signals.on_timeout: proceed)")
        truth = request.truth
        kind = query.form
        n = len(request.options) if request.options else None
        correct = bool(rng.random() < float(p_correct(kind, n, g, s)))
        value: Any = truth
        if kind == "choice" and truth is not None and request.options and not correct:
            others = [x for x in request.options if x != truth]
            value = str(others[int(rng.integers(len(others)))]) if others else truth
            correct = not others
        elif kind == "yes_no" and truth is not None and not correct:
            value = not bool(truth)
        elif kind == "points" and isinstance(truth, dict):
            pts = np.asarray(truth.get("points", []), dtype=float)
            value = {"points": (pts + self.rng.normal(0.0, self.options.point_noise_px, pts.shape)).tolist()}
            if "angle" in truth:
                value["angle"] = float(truth["angle"] + self.rng.normal(0.0, self.options.angle_noise_rad))
        median = float(median_response_time(s.t0(query.q_rd), g))
        rt = float(median * np.exp(rng.normal(0.0, s.response_time_log_sd)))
        return Answer(query.name, value, self.source, response_time_s=rt,
                      correct=None if truth is None else correct)


class TerminalResponder(ResponderBase):
    """Asks on the terminal: options by number, yes/no, or points as ``x,y x,y [angle]``."""

    source = "terminal"

    def __init__(self, options: Any = None, stdin=None, stdout=None):
        self.stdin = stdin or sys.stdin
        self.stdout = stdout or sys.stdout

    def ask(self, request: QueryRequest) -> Answer | None:
        print(f"\n[{request.query.name}] {request.prompt}", file=self.stdout)
        if not request.query.asks:  # an explanation: said, nothing to read
            return Answer(request.query.name, None, self.source)
        if request.options:
            for i, opt in enumerate(request.options, 1):
                print(f"  {i}. {opt}", file=self.stdout)
        line = self.stdin.readline()
        if not line:
            return None
        text = line.strip()
        kind = request.query.form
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
