"""The ``particle`` estimator: a particle filter over ``g_t``, ``λ_g`` and ``K(q)`` per query type.

Each particle ``i`` holds ``g_{t_k}^i`` (the engagement at the last answered query, at the
shared step ``t_k``), ``λ_g^i`` [1/s] and ``K^i(q)`` for every query type ``q``.

* **Prior** (the calibration): ``g_0^i ~ N(g_0, σ_g0²)``, ``ln λ_g^i ~ N(ln λ_g, σ_λ²)``,
  ``K^i(q) ~ N(K(q), σ_K²)``, clipped to [0, 1]; or, with a saved profile, the profile's
  ``λ_g`` and ``K`` particles and weights (``g_0`` from the prior: a new session).
* **Process model** (eq. 1 with noise): an answered query ``q`` at step ``t`` sets
  ``g_t^i = a^i·g_{t_k}^i + (1 − a^i)·K^i(q) + ε``, ``a^i = exp(−λ_g^i·δ_t)``,
  ``ε ~ N(0, σ_p²)``, clipped to [0, 1]; ``t_k ← t``. Between queries ``g_t^i = a^i·g_{t_k}^i``.
* **Observations** (``empc_core/models/observation.py``) weigh the particles by the likelihood
  of the response time, the correctness and the lapse of every query at the engagement it met
  (before its impulse), and of every self-report at ``g_t``.
* **Resampling**: systematic, when the effective sample size falls below ``ess_fraction·N``;
  then ``ln λ_g`` and ``K`` are jittered (σ_λ', σ_K') so that the parameters do not collapse.

The estimate is the weighted mean of ``g_t^i``, its sd and the 5–95 % weighted quantiles;
E-MPC plans with the weighted means of ``g_{t_k}``, ``exp(−λ_g·seconds_per_step)`` and ``K``.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ..errors import ConfigError
from ..models import EngagementState
from ..models.observation import (ObservationOptions, log_lik_correct, log_lik_lapse, log_lik_report,
                                  log_lik_response_time)
from .base import AnswerSignal, Estimate, EstimatorContext, PlanningModel

__all__ = ["ParticleOptions", "ParticleEstimator", "particle_estimator"]


class ParticleOptions(BaseModel):
    """Options of the particle filter (the same for every user and cell)."""

    model_config = ConfigDict(extra="forbid")

    particles: int = Field(1000, ge=10, le=1_000_000, description="N, the number of particles")
    g0_sd: float = Field(0.15, ge=0, description="σ_g0, prior sd of g_0 around the run's engagement.g0")
    lambda_log_sd: float = Field(0.5, ge=0, description="σ_λ, prior sd of ln λ_g around the calibrated λ_g")
    impact_sd: float = Field(0.3, ge=0, description="σ_K, prior sd of K(q) around the calibrated K(q)")
    process_sd: float = Field(0.03, ge=0, description="σ_p, process noise of g at a query's impulse")
    jitter_lambda_log_sd: float = Field(0.03, ge=0, description="σ_λ', jitter of ln λ_g after resampling")
    jitter_impact_sd: float = Field(0.02, ge=0, description="σ_K', jitter of K(q) after resampling")
    ess_fraction: float = Field(0.5, gt=0, le=1, description="resample when ESS < ess_fraction·N")
    observation: ObservationOptions = Field(default_factory=ObservationOptions,
                                            description="the observation model the signals are weighed by")
    seed: int = Field(0, description="seed of the filter's own randomness (mixed with the run's)")


class ParticleEstimator:
    """The filter of the module docstring; arrays are shape (N,) and (N, Q)."""

    def __init__(self, options: ParticleOptions, context: EstimatorContext):
        self.options = o = options
        self.params = context.params
        self.names = list(context.queries.names)
        self.rng = np.random.default_rng([o.seed, context.seed, 11])
        n = o.particles
        p = context.params
        self.g_tk = np.clip(p.g0 + o.g0_sd * self.rng.standard_normal(n), 0.0, 1.0)
        self.t_k = 0
        profile = context.profile
        if profile is not None and profile.get("estimator") == "particle":
            self._load(profile, n)
        else:
            self.log_lambda = np.log(p.lambda_g) + o.lambda_log_sd * self.rng.standard_normal(n)
            k_cal = np.array([q.impact for q in context.queries], dtype=float)
            self.impacts = np.clip(k_cal[None, :] + o.impact_sd * self.rng.standard_normal((n, len(k_cal))), 0.0, 1.0)
            self.log_w = np.full(n, -np.log(n))
        self._column = {name: j for j, name in enumerate(self.names)}
        # λ_g stays within a factor e^5 ≈ 150 of the calibration: the jitter's random walk cannot run away
        self._log_lambda_range = (float(np.log(p.lambda_g)) - 5.0, float(np.log(p.lambda_g)) + 5.0)

    # -- the state -----------------------------------------------------------------------
    @property
    def weights(self) -> np.ndarray:
        """Normalised weights, shape (N,), summing to 1."""
        w = np.exp(self.log_w - self.log_w.max())
        return w / w.sum()

    def _decay(self, steps: int) -> np.ndarray:
        """``a^i`` over ``steps`` task steps, shape (N,)."""
        return np.exp(-np.exp(self.log_lambda) * self.params.seconds_per_step * steps)

    def particles_at(self, t: int) -> np.ndarray:
        """``g_t^i`` if nothing is answered until ``t``, shape (N,)."""
        return self.g_tk * self._decay(t - self.t_k)

    @property
    def state(self) -> EngagementState:
        """The weighted mean ``g_{t_k}`` at ``t_k``."""
        return EngagementState(float(self.weights @ self.g_tk), self.t_k)

    def value(self, t: int) -> float:
        """The posterior mean of ``g_t``."""
        return float(self.weights @ self.particles_at(t))

    def estimate(self, t: int) -> Estimate:
        w = self.weights
        g = self.particles_at(t)
        mean = float(w @ g)
        sd = float(np.sqrt(max(0.0, w @ (g - mean) ** 2)))
        order = np.argsort(g)
        cdf = np.cumsum(w[order])
        lo = float(g[order][min(len(g) - 1, np.searchsorted(cdf, 0.05))])
        hi = float(g[order][min(len(g) - 1, np.searchsorted(cdf, 0.95))])
        return Estimate(mean, sd, lo, hi)

    def planning(self) -> PlanningModel:
        w = self.weights
        decay = float(w @ self._decay(1))
        impacts = {name: float(np.clip(w @ self.impacts[:, j], 0.0, 1.0)) for j, name in enumerate(self.names)}
        return PlanningModel(EngagementState(float(np.clip(w @ self.g_tk, 0.0, 1.0)), self.t_k), decay, impacts)

    # -- updates ---------------------------------------------------------------------------
    def observe(self, t: int, impact: float | None) -> float:
        """The legacy call (an impact without a query name) is not enough for this filter."""
        raise TypeError("ParticleEstimator needs the query: the session calls observe_answer")

    def observe_answer(self, signal: AnswerSignal) -> None:
        """Weigh by what the answer (or its absence) says about ``g``, then apply the impulse."""
        o = self.options.observation
        q = signal.query
        g_minus = self.particles_at(signal.t)
        ll = np.zeros_like(g_minus)
        if signal.could_lapse and o.on_timeout == "proceed":
            ll += log_lik_lapse(not signal.answered, g_minus, o)
        if signal.answered:
            if signal.response_time_s is not None and signal.response_time_s > 0:
                ll += log_lik_response_time(signal.response_time_s, o.t0(q.q_rd), g_minus, o)
            if signal.correct is not None:
                ll += log_lik_correct(bool(signal.correct), q.answer_kind, signal.n_options, g_minus, o)
        self._weigh(ll)
        if signal.answered:
            self._impulse(signal.t, q.name)

    def observe_report(self, t: int, value: float) -> None:
        """A self-report ``value`` of ``g_t``."""
        self._weigh(log_lik_report(float(value), self.particles_at(t), self.options.observation))

    def _impulse(self, t: int, query: str) -> None:
        j = self._column.get(query)
        if j is None:
            raise ConfigError(f"estimator 'particle': query {query!r} is not in the query set {self.names}")
        a = self._decay(t - self.t_k)
        noise = self.options.process_sd * self.rng.standard_normal(a.size) if t > self.t_k else 0.0
        self.g_tk = np.clip(a * self.g_tk + (1.0 - a) * self.impacts[:, j] + noise, 0.0, 1.0)
        self.t_k = t

    def _weigh(self, log_lik: np.ndarray) -> None:
        """Multiply the weights by the likelihood; an observation no particle can explain
        (every likelihood 0 or not finite) is ignored rather than emptying the filter."""
        log_w = self.log_w + np.where(np.isnan(log_lik), -np.inf, log_lik)
        top = log_w.max()
        if not np.isfinite(top):
            return
        log_w -= top
        log_w -= np.log(np.exp(log_w).sum())
        self.log_w = log_w
        w = np.exp(log_w)
        if 1.0 / float(w @ w) < self.options.ess_fraction * w.size:
            self._resample(w)

    def _resample(self, w: np.ndarray) -> None:
        n = w.size
        positions = (self.rng.random() + np.arange(n)) / n
        idx = np.minimum(np.searchsorted(np.cumsum(w), positions), n - 1)
        o = self.options
        self.g_tk = self.g_tk[idx]
        self.log_lambda = np.clip(self.log_lambda[idx] + o.jitter_lambda_log_sd * self.rng.standard_normal(n),
                                  self._log_lambda_range[0], self._log_lambda_range[1])
        self.impacts = np.clip(self.impacts[idx] + o.jitter_impact_sd * self.rng.standard_normal(self.impacts.shape),
                               0.0, 1.0)
        self.log_w = np.full(n, -np.log(n))

    # -- per-user profile ------------------------------------------------------------------
    def profile(self) -> dict:
        """What a next session of the same user starts from: the ``λ_g`` and ``K`` particles and
        their weights (JSON-serialisable)."""
        return {"estimator": "particle", "queries": self.names,
                "lambda_g": np.exp(self.log_lambda).tolist(), "impacts": self.impacts.tolist(),
                "weights": self.weights.tolist()}

    def _load(self, profile: dict, n: int) -> None:
        names = profile.get("queries")
        try:
            lam = np.asarray(profile["lambda_g"], dtype=float)
            k = np.asarray(profile["impacts"], dtype=float)
            w = np.asarray(profile["weights"], dtype=float)
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f"user profile: not a particle profile ({exc})") from None
        if names != self.names:
            raise ConfigError(f"user profile: its queries {names} are not this domain's {self.names}")
        if lam.ndim != 1 or k.shape != (lam.size, len(self.names)) or w.shape != lam.shape or np.any(lam <= 0) \
                or np.any(w < 0) or not w.sum() > 0:
            raise ConfigError("user profile: lambda_g, impacts and weights do not fit together")
        w = w / w.sum()
        if lam.size != n:  # another particle count: draw n from the saved ones
            idx = self.rng.choice(lam.size, size=n, p=w)
            lam, k, w = lam[idx], k[idx], np.full(n, 1.0 / n)
        self.log_lambda = np.log(lam)
        self.impacts = np.clip(k, 0.0, 1.0)
        self.log_w = np.log(np.maximum(w, 1e-300))


def particle_estimator(options: ParticleOptions, context: EstimatorContext) -> ParticleEstimator:
    """Registry factory of ``particle``."""
    return ParticleEstimator(options, context)


particle_estimator.Options = ParticleOptions
