"""The ``particle`` estimator: a particle filter over ``g_t``, ``λ_g`` and ``K(q)`` per query type.

Each particle ``i`` holds ``g_{t_k}^i`` (the engagement at the last answered query, at the
shared step ``t_k``), ``λ_g^i`` [1/s], ``K^i(q)`` for every query type ``q`` and whether it is
one of the calibration's (``calibrated^i``).

* **Prior** (the calibration and its alternative): ``g_0^i ~ N(g_0, σ_g0²)`` clipped to [0, 1]
  for every particle. A share ``π_0`` (``calibration_prior``) of the particles is the hypothesis
  *H0, the calibration holds for this person*: their ``λ_g`` and ``K(q)`` are the calibrated
  ones, never jittered. The others are *H1, it does not*: ``ln λ_g^i = ln λ_g + σ_λ·z_0^i``,
  ``K^i(q_j) = clip(K(q_j) + σ_K·z_j^i, 0, 1)`` with ``z^i`` (dimension ``d = 1 + Q``) drawn
  from the alternative's prior: ``nonlocal`` (the default), ``z = r·u`` with ``u`` uniform on
  the unit sphere and ``r ~ χ_{d+2}``, i.e. the moment prior of density ``∝ |z|²·N(z; 0, I)``,
  which vanishes at the calibration (Johnson & Rossell 2010: with an alternative that also
  holds the calibration's neighbourhood the evidence for a right calibration grows only
  slowly); or ``normal``, ``z ~ N(0, I)``. The posterior share of H0 is the weight of the
  calibrated particles (:attr:`ParticleEstimator.calibration_share`). With a saved profile,
  the profile's ``λ_g``, ``K`` and ``calibrated`` particles and weights (``g_0`` from the
  prior: a new session).
* **Process model** (eq. 1 with noise): an answered query ``q`` at step ``t`` sets
  ``g_t^i = a^i·g_{t_k}^i + (1 − a^i)·K^i(q) + ε``, ``a^i = exp(−λ_g^i·δ_t)``,
  ``ε ~ N(0, σ_p²)``, clipped to [0, 1]; ``t_k ← t``. Between queries ``g_t^i = a^i·g_{t_k}^i``.
* **Observations** (``empc_core/models/observation.py``) weigh the particles by the likelihood
  of the response time, the correctness and the lapse of every query at the engagement it met
  (before its impulse), of every self-report at ``g_t``, and (``observation.gaze``, off by
  default) of the share of a step's camera frames on a task target at ``g_t``.
* **Resampling**: systematic, when the effective sample size falls below ``ess_fraction·N``;
  then ``ln λ_g`` and ``K`` of the H1 particles are jittered (σ_λ', σ_K') so that the
  parameters do not collapse (an H0 particle stays the calibration's).

The estimate is the weighted mean of ``g_t^i``, its sd and the 5–95 % weighted quantiles.
E-MPC plans with one point of the posterior: by default the weighted *median* of each of
``g_{t_k}``, ``exp(−λ_g·seconds_per_step)`` and ``K(q)`` (``plan_with: median``); or their
weighted means (``mean``). The median is the point estimate under absolute error; with the
two hypotheses it stays exactly at the calibration at least while H0 holds more than half the
weight (and longer while the alternative's weight lies on both sides of it) and follows the
alternative once the data put more than half the weight on one side, where the mean would move
the plan off a right calibration as soon as the alternative holds any weight (at ``f = 1`` in
``empc robustness`` it does, by 1 %: ``docs/model.md``). Weighted sums are numpy's pairwise sums,
not BLAS dot products, so that no number depends on the machine's BLAS threads.
"""

from __future__ import annotations

import functools
import math
from typing import Literal

import numpy as np

from pydantic import BaseModel, ConfigDict, Field

from ..errors import ConfigError
from ..models import EngagementState
from ..models.observation import (ObservationOptions, log_lik_correct, log_lik_gaze, log_lik_lapse,
                                  log_lik_report, log_lik_response_time)
from .base import AnswerSignal, Estimate, EstimatorBase, EstimatorContext, PlanningModel

__all__ = ["ParticleOptions", "ParticleEstimator", "particle_estimator"]


_sum = functools.partial(np.add.reduce, axis=None)  # (what np.sum calls, without its argument handling)


def _wsum(w: np.ndarray, x: np.ndarray) -> float:
    """``Σ_i w_i·x_i`` by numpy's pairwise summation, not a BLAS dot product: the same number
    whatever BLAS library or thread count the machine has (a dot product's sum may be split
    differently), so that a run's decisions do not depend on the machine."""
    return float(_sum(w * x))


def _weighted_quantiles(x: np.ndarray, w: np.ndarray, qs, order: np.ndarray | None = None) -> list[float]:
    """The smallest ``x_i`` whose cumulative weight (in the order of ``x``) reaches each of
    ``qs`` (a sequence or an array of probabilities; the last ``x_i`` for one beyond the total).
    ``order``: ``x``'s stable ``argsort``, when it is known already."""
    if order is None:
        order = x.argsort(kind="stable")
    at = w[order].cumsum().searchsorted(qs)
    np.minimum(at, x.size - 1, out=at)
    return x[order[at]].tolist()


def _clip01(x: float) -> float:
    """``float(np.clip(x, 0.0, 1.0))`` of a float without numpy's call: its ``maximum``, then its
    ``minimum``, each keeping the first operand when the two are equal or it is NaN (so −0.0 and
    NaN come back as numpy gives them)."""
    x = x if x >= 0.0 or x != x else 0.0
    return x if x <= 1.0 or x != x else 1.0


#: The estimate's interval (the 5 % and 95 % weighted quantiles) and the weighted median.
_INTERVAL = np.array([0.05, 0.95])
_MEDIAN = np.array([0.5])
_INTERVAL.setflags(write=False)
_MEDIAN.setflags(write=False)


class ParticleOptions(BaseModel):
    """Options of the particle filter (the same for every user and cell)."""

    model_config = ConfigDict(extra="forbid")

    particles: int = Field(1000, ge=10, le=1_000_000, description="N, the number of particles")
    g0_sd: float = Field(0.15, ge=0, description="σ_g0, prior sd of g_0 around the run's engagement.g0")
    lambda_log_sd: float = Field(0.5, ge=0, description="σ_λ, the scale of H1's prior of ln λ_g around the calibrated λ_g")
    impact_sd: float = Field(0.3, ge=0, description="σ_K, the scale of H1's prior of K(q) around the calibrated K(q)")
    process_sd: float = Field(0.03, ge=0, description="σ_p, process noise of g at a query's impulse")
    jitter_lambda_log_sd: float = Field(0.03, ge=0, description="σ_λ', jitter of ln λ_g after resampling")
    jitter_impact_sd: float = Field(0.02, ge=0, description="σ_K', jitter of K(q) after resampling")
    ess_fraction: float = Field(0.5, gt=0, le=1, description="resample when ESS < ess_fraction·N")
    calibration_prior: float = Field(
        0.5, ge=0, le=1, description="π_0, the prior probability that the calibration holds for this person (H0): "
                                     "that share of the particles keeps the calibrated λ_g and K(q); 0: every "
                                     "particle draws them from the alternative")
    plan_with: Literal["median", "mean"] = Field(
        "median", description="the point of the posterior E-MPC plans with: each quantity's weighted median "
                              "(at the calibration at least while H0 is the more probable) or mean")
    alternative: Literal["nonlocal", "normal"] = Field(
        "nonlocal", description="the prior of the other particles' deviation z from the calibration, in units of "
                                "(σ_λ, σ_K): nonlocal, density ∝ |z|²·N(z; 0, I) (zero at the calibration); "
                                "normal, N(0, I)")
    observation: ObservationOptions = Field(default_factory=ObservationOptions,
                                            description="the observation model the signals are weighed by")
    seed: int = Field(0, ge=0, description="seed of the filter's own randomness (mixed with the run's; >= 0)")


class ParticleEstimator(EstimatorBase):
    """The filter of the module docstring; arrays are shape (N,) and (N, Q)."""

    def __init__(self, options: ParticleOptions, context: EstimatorContext):
        self.options = o = options
        self.params = context.params
        self._memo: dict = {}  # what is derived from the particles (_derived)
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
            k_cal = np.array([q.impact for q in context.queries], dtype=float)
            z = self._deviations(n, 1 + k_cal.size)
            self.calibrated = np.arange(n) < int(round(o.calibration_prior * n))
            z[self.calibrated] = 0.0
            self.log_lambda = np.log(p.lambda_g) + o.lambda_log_sd * z[:, 0]
            self.impacts = np.clip(k_cal[None, :] + o.impact_sd * z[:, 1:], 0.0, 1.0)
            self.log_w = np.full(n, -np.log(n))
        self._column = {name: j for j, name in enumerate(self.names)}
        # λ_g stays within a factor e^5 ≈ 150 of the calibration: the jitter's random walk cannot run away
        self._log_lambda_range = (float(np.log(p.lambda_g)) - 5.0, float(np.log(p.lambda_g)) + 5.0)

    def _deviations(self, n: int, d: int) -> np.ndarray:
        """``z^i`` of the alternative's prior, shape (N, d): column 0 for ``ln λ_g``, then one per
        query type (module docstring)."""
        if self.options.alternative == "normal":
            return np.column_stack([self.rng.standard_normal(n), self.rng.standard_normal((n, d - 1))])
        u = self.rng.standard_normal((n, d))
        u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-300)
        return u * np.sqrt(self.rng.chisquare(d + 2, n))[:, None]

    # -- the state -----------------------------------------------------------------------
    def _derived(self, name, source: np.ndarray, make):
        """``make()``, remembered while ``source`` is the array it was derived from: every update
        of the filter assigns new arrays (``g_tk``, ``log_lambda``, ``impacts``, ``log_w``) and
        never writes into them, so a value derived from one stays valid as long as it is held.
        The same operations on the same arrays: the same numbers as computing it anew."""
        hit = self._memo.get(name)
        if hit is not None and hit[0] is source:
            return hit[1]
        value = make()
        if isinstance(value, np.ndarray):
            value.setflags(write=False)
        self._memo[name] = (source, value)
        return value

    @property
    def weights(self) -> np.ndarray:
        """Normalised weights, shape (N,), summing to 1 (read-only)."""
        def normalised():
            w = np.exp(self.log_w - self.log_w.max())
            return w / w.sum()
        return self._derived("weights", self.log_w, normalised)

    def _decay(self, steps: int) -> np.ndarray:
        """``a^i`` over ``steps`` task steps, shape (N,) (read-only)."""
        table = self._derived("decays", self.log_lambda, dict)
        a = table.get(steps)
        if a is None:
            rates = self._derived("rates", self.log_lambda,
                                  lambda: -np.exp(self.log_lambda) * self.params.seconds_per_step)
            a = table[steps] = np.exp(rates * steps)
            a.setflags(write=False)
        return a

    def _order(self, name, source: np.ndarray, x) -> np.ndarray:
        """The stable ``argsort`` of ``x()``, an array derived from ``source`` (remembered while it is held)."""
        return self._derived(name, source, lambda: np.argsort(x(), kind="stable"))

    def particles_at(self, t: int) -> np.ndarray:
        """``g_t^i`` if nothing is answered until ``t``, shape (N,)."""
        return self.g_tk * self._decay(t - self.t_k)

    @property
    def calibration_share(self) -> float:
        """The posterior probability of H0 (the calibration holds): the calibrated particles' weight."""
        return float(self.weights[self.calibrated].sum())

    @property
    def state(self) -> EngagementState:
        """The weighted mean ``g_{t_k}`` at ``t_k``."""
        return EngagementState(_wsum(self.weights, self.g_tk), self.t_k)

    def value(self, t: int) -> float:
        """The posterior mean of ``g_t``."""
        return _wsum(self.weights, self.particles_at(t))

    def estimate(self, t: int) -> Estimate:
        w = self.weights
        g = self.particles_at(t)
        mean = _wsum(w, g)
        sd = math.sqrt(max(0.0, _wsum(w, (g - mean) ** 2)))  # (correctly rounded, as np.sqrt)
        # at the step of the last answer g_t is g_{t_k} (times a^0 = 1 exactly): its order is known
        order = self._order("g_tk", self.g_tk, lambda: self.g_tk) if t == self.t_k else None
        lo, hi = _weighted_quantiles(g, w, _INTERVAL, order)
        return Estimate(mean, sd, lo, hi)

    def planning(self) -> PlanningModel:
        """The model E-MPC plans with: each quantity's weighted median (``plan_with: median``,
        the default) or weighted mean over the particles. Between two observations (the steps
        where nothing is asked or reported) it is the same: remembered, the same object."""
        now = (self.log_w, self.g_tk, self.log_lambda, self.impacts)
        hit = self._memo.get("planning")
        if hit is not None and hit[1] == (self.t_k, self.options.plan_with) and all(
                a is b for a, b in zip(hit[0], now)):
            return hit[2]
        model = self._planning()
        self._memo["planning"] = (now, (self.t_k, self.options.plan_with), model)
        return model

    def _planning(self) -> PlanningModel:
        w = self.weights
        if self.options.plan_with == "mean":
            decay = _wsum(w, self._decay(1))
            impacts = {name: _clip01(_wsum(w, self.impacts[:, j])) for j, name in enumerate(self.names)}
            g = _wsum(w, self.g_tk)
        else:
            decay, *ks, g = self._medians(w)
            impacts = {name: _clip01(k) for name, k in zip(self.names, ks)}
        return PlanningModel(EngagementState(_clip01(g), self.t_k), decay, impacts)

    def _medians(self, w: np.ndarray) -> list[float]:
        """The weighted medians (:func:`_weighted_quantiles` at 0.5) of ``exp(−λ_g·δ)``, of each
        ``K(q)`` and of ``g_{t_k}``. The parameters' in one pass over them stacked: the same
        numbers (each row's cumulative sum runs in the order of that quantity, as ``np.cumsum``
        of the row alone does; the count of sums below 0.5 is ``searchsorted``'s index in a
        nondecreasing row); they change only at a resampling, ``g_{t_k}`` at every answer, so it
        is not stacked with them. ``exp(−λ·δ)`` is monotone in ``λ``, so the median decay is
        the median ``λ``'s; the orders change only when the particles do (remembered)."""
        decay = self._decay(1)
        parts = (self._order("decay", self.log_lambda, lambda: decay),
                 *[self._order(("impact", j), self.impacts, lambda j=j: self.impacts[:, j])
                   for j in range(len(self.names))])
        hit = self._memo.get("median_orders")
        if hit is None or not all(a is b for a, b in zip(hit[0], parts)):
            values = np.vstack((decay, self.impacts.T))
            rows = np.arange(values.shape[0])
            hit = self._memo["median_orders"] = (parts, np.stack(parts), values, rows)
        _, orders, values, rows = hit
        at = np.count_nonzero(w[orders].cumsum(axis=1) < 0.5, axis=1)
        np.minimum(at, w.size - 1, out=at)
        g = _weighted_quantiles(self.g_tk, w, _MEDIAN, self._order("g_tk", self.g_tk, lambda: self.g_tk))[0]
        return [*values[rows, orders[rows, at]].tolist(), g]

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
                ll += log_lik_correct(bool(signal.correct), q.form, signal.n_options, g_minus, o)
        self._weigh(ll)
        if signal.answered:
            self._impulse(signal.t, q.name)

    def observe_report(self, t: int, value: float) -> None:
        """A self-report ``value`` of ``g_t``."""
        self._weigh(log_lik_report(float(value), self.particles_at(t), self.options.observation))

    def observe_gaze(self, t: int, on_target: int, frames: int, g_des: float) -> None:
        """Of step ``t``'s ``frames`` camera frames with a face, ``on_target`` were on a task
        target (``observation.gaze``; ignored when it is off)."""
        o = self.options.observation
        if o.gaze and frames > 0:
            self._weigh(log_lik_gaze(int(on_target), int(frames), self.particles_at(t), g_des, o))

    def _impulse(self, t: int, query: str) -> None:
        j = self._column.get(query)
        if j is None:
            raise ConfigError(f"estimator 'particle': query {query!r} is not in the query set {self.names}")
        a = self._decay(t - self.t_k)
        noise = self.options.process_sd * self.rng.standard_normal(a.size) if t > self.t_k else 0.0
        self.g_tk = (a * self.g_tk + (1.0 - a) * self.impacts[:, j] + noise).clip(0.0, 1.0)
        self.t_k = t

    def _weigh(self, log_lik: np.ndarray) -> None:
        """Multiply the weights by the likelihood; an observation no particle can explain
        (every likelihood 0 or not finite) is ignored rather than emptying the filter."""
        log_w = self.log_w + np.where(np.isnan(log_lik), -np.inf, log_lik)
        top = float(log_w.max())
        if not math.isfinite(top):
            return
        log_w -= top
        log_w -= np.log(_sum(np.exp(log_w)))
        self.log_w = log_w
        w = np.exp(log_w)
        if 1.0 / _wsum(w, w) < self.options.ess_fraction * w.size:
            self._resample(w)

    def _resample(self, w: np.ndarray) -> None:
        n = w.size
        positions = (self.rng.random() + np.arange(n)) / n
        idx = np.minimum(np.searchsorted(np.cumsum(w), positions), n - 1)
        o = self.options
        self.g_tk = self.g_tk[idx]
        self.calibrated = self.calibrated[idx]
        free = ~self.calibrated
        self.log_lambda = np.where(free, np.clip(
            self.log_lambda[idx] + o.jitter_lambda_log_sd * self.rng.standard_normal(n),
            self._log_lambda_range[0], self._log_lambda_range[1]), self.log_lambda[idx])
        jittered = np.clip(self.impacts[idx] + o.jitter_impact_sd * self.rng.standard_normal(self.impacts.shape), 0.0, 1.0)
        self.impacts = np.where(free[:, None], jittered, self.impacts[idx])
        self.log_w = np.full(n, -np.log(n))

    # -- the saved state of a person (--estimator-state) -----------------------------------
    def profile(self) -> dict:
        """What a next session of the same user starts from: the ``λ_g`` and ``K`` particles, which
        of them are the calibration's, and their weights (JSON-serialisable)."""
        return {"estimator": "particle", "queries": self.names,
                "lambda_g": np.exp(self.log_lambda).tolist(), "impacts": self.impacts.tolist(),
                "calibrated": self.calibrated.tolist(), "weights": self.weights.tolist()}

    def _load(self, profile: dict, n: int) -> None:
        names = profile.get("queries")
        try:
            lam = np.asarray(profile["lambda_g"], dtype=float)
            k = np.asarray(profile["impacts"], dtype=float)
            w = np.asarray(profile["weights"], dtype=float)
            # (a profile written before the calibration hypothesis: every particle is H1's)
            cal = np.asarray(profile.get("calibrated", [False] * len(profile["weights"])), dtype=bool)
        except KeyError as exc:
            raise ConfigError(f"estimator state: not the particle filter's: it has no {exc.args[0]!r}") from None
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"estimator state: not the particle filter's ({exc})") from None
        if names != self.names:
            raise ConfigError(f"estimator state: its queries {names} are not this domain's {self.names}")
        if lam.ndim != 1 or k.shape != (lam.size, len(self.names)) or w.shape != lam.shape or cal.shape != lam.shape \
                or np.any(lam <= 0) or np.any(w < 0) or not w.sum() > 0:
            raise ConfigError("estimator state: lambda_g, impacts, calibrated and weights do not fit together")
        for name, values in (("lambda_g", lam), ("impacts", k), ("weights", w)):
            if not np.all(np.isfinite(values)):
                raise ConfigError(f"estimator state: {name} holds a value that is not a finite number "
                                  f"({float(values[~np.isfinite(values)].flat[0])}); the filter never writes one")
        if np.any((k < 0) | (k > 1)):
            raise ConfigError(f"estimator state: impacts must lie in [0, 1] (K(q), as the filter writes them), got "
                              f"{k[(k < 0) | (k > 1)].flat[0]:g}")
        w = w / w.sum()
        if lam.size != n:  # another particle count: draw n from the saved ones
            idx = self.rng.choice(lam.size, size=n, p=w)
            lam, k, w, cal = lam[idx], k[idx], np.full(n, 1.0 / n), cal[idx]
        self.calibrated = cal
        self.log_lambda = np.log(lam)
        self.impacts = np.clip(k, 0.0, 1.0)
        self.log_w = np.log(np.maximum(w, 1e-300))


def particle_estimator(options: ParticleOptions, context: EstimatorContext) -> ParticleEstimator:
    """Registry factory of ``particle``."""
    return ParticleEstimator(options, context)


particle_estimator.Options = ParticleOptions
