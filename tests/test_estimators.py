"""Engagement estimators and the simulated user's signals: values worked by hand, invariants."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from empc_core.config import parse_run_config
from empc_core.domain import QuerySet, QueryType
from empc_core.errors import ConfigError
from empc_core.estimators import (AnswerSignal, EstimatorContext, OpenLoopEstimator, ParticleEstimator, ParticleOptions,
                                  read_profile, write_profile)
from empc_core.models import EngagementParams, OpenLoopEngagement
from empc_core.models.observation import (ObservationOptions, log_lik_report, median_response_time, p_correct,
                                          p_lapse)
from empc_core.runner import build_session

PARAMS = EngagementParams(1 / 60, 30.0, 0.1)
HARD = QueryType("draw", 2, 2, 1.0, frozenset({"skewer"}), "points")
EASY = QueryType("mcq", 1, 1, 0.5, frozenset(), "choice")
QUERIES = QuerySet([HARD, EASY])
OBS = ObservationOptions()


def test_the_observation_model_by_hand():
    assert float(median_response_time(12.0, 0.0)) == 12.0
    assert float(median_response_time(12.0, 1.0)) == pytest.approx(6.0)
    assert float(median_response_time(4.0, 0.5)) == pytest.approx(4.0 / math.sqrt(2.0))
    assert OBS.t0(2) == 12.0 and OBS.t0(1) == 4.0
    # guess + (1 - guess - slip)·g with guess = 1/4, slip 0.05
    assert float(p_correct("choice", 4, 0.0, OBS)) == pytest.approx(0.25)
    assert float(p_correct("choice", 4, 1.0, OBS)) == pytest.approx(0.95)
    assert float(p_correct("yes_no", None, 0.5, OBS)) == pytest.approx(0.5 + 0.45 * 0.5)
    assert float(p_correct("points", None, 0.5, OBS)) == pytest.approx(0.725)
    assert float(p_lapse(0.5, OBS)) == pytest.approx(0.3 * 0.25)
    assert float(p_lapse(1.0, OBS)) == 0.0


def test_a_clipped_self_report_weighs_by_the_mass_beyond_the_bound():
    # P(g + N(0, 0.1²) <= 0 | g = 0) = 1/2
    assert float(log_lik_report(0.0, 0.0, OBS)) == pytest.approx(math.log(0.5))
    assert float(log_lik_report(1.0, 1.0, OBS)) == pytest.approx(math.log(0.5))


def _filter(**options) -> ParticleEstimator:
    return ParticleEstimator(ParticleOptions(**options), EstimatorContext(PARAMS, QUERIES, seed=3))


def test_two_particles_weighed_by_a_response_time_by_hand():
    pf = _filter(particles=10)
    pf.g_tk = np.array([0.2, 0.8])
    pf.log_lambda = np.log(np.array([1e-12, 1e-12]))  # no decay over one step
    pf.impacts = np.array([[1.0, 0.5], [1.0, 0.5]])
    pf.log_w = np.log(np.array([0.5, 0.5]))
    rt = 4.0 * math.exp(-math.log(2) * 0.8)  # the median of the particle at 0.8 (easy query)
    pf.observe_answer(AnswerSignal(1, EASY, True, rt, None, 4, False))
    # z of the particle at 0.2: ln 2·0.6 / 0.5; its weight relative to the other exp(−z²/2)
    ratio = math.exp(-0.5 * (math.log(2) * 0.6 / 0.5) ** 2)
    np.testing.assert_allclose(pf.weights, [ratio / (1 + ratio), 1 / (1 + ratio)], rtol=1e-9)
    # then the impulse of eq. 1: a ≈ 1 over one step, so g stays (no noise added at a = 1 ... nearly)
    assert pf.t_k == 1


def test_weights_normalise_after_every_kind_of_observation():
    pf = _filter(particles=500)
    signals = [AnswerSignal(1, HARD, True, 9.0, True), AnswerSignal(2, EASY, False, could_lapse=True),
               AnswerSignal(2, EASY, True, 2.0, False, 4, True), AnswerSignal(5, HARD, True, 30.0, False)]
    for s in signals:
        pf.observe_answer(s)
        assert pf.weights.sum() == pytest.approx(1.0) and np.all(pf.weights >= 0)
    pf.observe_report(6, 0.7)
    assert pf.weights.sum() == pytest.approx(1.0)
    est = pf.estimate(6)
    assert 0.0 <= est.lo <= est.mean <= est.hi <= 1.0 and est.sd >= 0


def test_without_spread_or_observations_the_filter_is_the_open_loop_model():
    pf = _filter(particles=50, g0_sd=0, lambda_log_sd=0, impact_sd=0, process_sd=0)
    ol = OpenLoopEngagement(PARAMS)
    for t, q in [(2, HARD), (3, EASY), (7, HARD)]:
        pf.observe_answer(AnswerSignal(t, q, True))  # the answer's signals unknown: the process model only
        ol.observe(t, q.impact)
        for s in range(t, t + 3):
            assert pf.value(s) == pytest.approx(ol.value(s), abs=1e-12)
    plan = pf.planning()
    assert plan.state.g_tk == pytest.approx(ol.state.g_tk) and plan.state.t_k == ol.state.t_k
    assert plan.step_decay == pytest.approx(PARAMS.step_decay)
    assert plan.impacts == pytest.approx({"draw": 1.0, "mcq": 0.5})


def test_without_observations_the_mean_follows_the_open_loop_prediction():
    # g_0 spread, symmetric and away from the bounds: the mean of g_t is the open-loop g_t
    # (eq. 1 is linear in g) within the Monte-Carlo error of N = 20000 particles
    ctx = EstimatorContext(EngagementParams(1 / 60, 30.0, 0.5), QUERIES, seed=1)
    pf = ParticleEstimator(ParticleOptions(particles=20000, g0_sd=0.05, lambda_log_sd=0, impact_sd=0, process_sd=0.01),
                           ctx)
    ol = OpenLoopEngagement(ctx.params)
    for t, q in [(1, EASY), (4, EASY)]:
        pf.observe_answer(AnswerSignal(t, q, True))
        ol.observe(t, q.impact)
    for t in (4, 6, 9):
        assert abs(pf.value(t) - ol.value(t)) < 4 * 0.05 / math.sqrt(20000)


def test_a_profile_carries_lambda_and_impacts_and_is_checked(tmp_path):
    pf = _filter(particles=100)
    for t in range(1, 6):
        pf.observe_answer(AnswerSignal(t, HARD, True, 5.0, True))
    path = tmp_path / "user.json"
    write_profile(path, pf.profile())
    profile = read_profile(path)
    again = ParticleEstimator(ParticleOptions(particles=100), EstimatorContext(PARAMS, QUERIES, profile=profile, seed=9))
    np.testing.assert_allclose(np.exp(again.log_lambda), np.exp(pf.log_lambda))
    np.testing.assert_allclose(again.impacts, pf.impacts)
    assert again.t_k == 0  # a new session: engagement from the prior
    assert read_profile(tmp_path / "absent.json") is None
    (tmp_path / "bad.json").write_text("[1, 2]")
    with pytest.raises(ConfigError, match="bad.json"):
        read_profile(tmp_path / "bad.json")
    other = QuerySet([EASY])
    with pytest.raises(ConfigError, match="queries"):
        ParticleEstimator(ParticleOptions(particles=100), EstimatorContext(PARAMS, other, profile=profile))


def test_open_loop_estimator_is_the_paper_model():
    est = OpenLoopEstimator(PARAMS)
    est.observe(2, 1.0)
    e = est.estimate(4)
    assert e.mean == est.value(4) == e.lo == e.hi and e.sd == 0.0


def _config(**sections) -> dict:
    cfg = {"domain": {"name": "feeding"}, "user": {"impacts": {"draw_points": 1.0, "shape_mcq": 0.5}}}
    cfg.update(sections)
    return cfg


def test_the_oracle_is_refused_with_a_real_person():
    cfg = parse_run_config(_config(estimator={"name": "oracle"}, responder={"name": "tablet"}), "run.yaml")
    with pytest.raises(ConfigError) as err:
        build_session(cfg, "run.yaml")
    msg = str(err.value)
    assert "run.yaml: estimator.name: 'oracle'" in msg and "'tablet'" in msg and "open_loop, particle" in msg


def test_estimator_errors_name_the_file_key_value_and_what_is_allowed():
    cfg = parse_run_config(_config(estimator={"name": "kalman"}), "run.yaml")
    with pytest.raises(ConfigError, match=r"run.yaml: estimator.name: unknown estimator 'kalman'; registered estimators: "
                                          r"open_loop, oracle, particle"):
        build_session(cfg, "run.yaml")
    cfg = parse_run_config(_config(estimator={"name": "particle", "options": {"particles": 3}}), "run.yaml")
    with pytest.raises(ConfigError, match=r"run.yaml: estimator.options.particles: .*10.*\(got 3\)"):
        build_session(cfg, "run.yaml")
    with pytest.raises(ConfigError, match=r"run.yaml: estimator.options: estimator 'oracle' takes no options"):
        build_session(parse_run_config(_config(estimator={"name": "oracle", "options": {"x": 1}}), "run.yaml"),
                      "run.yaml")


def test_the_default_estimator_and_the_registered_open_loop_give_the_same_run():
    base = _config(domain={"name": "feeding", "options": {"p_success": 0.7}})
    one = build_session(parse_run_config(base)).run(seed=4)
    two = build_session(parse_run_config({**base, "estimator": {"name": "open_loop"}})).run(seed=4)
    assert [s.__dict__ for s in one.steps] == [s.__dict__ for s in two.steps]
    s = build_session(parse_run_config(base))
    s._estimator = None  # the legacy engagement_estimator argument
    assert [r.__dict__ for r in s.run(seed=4).steps] == [r.__dict__ for r in one.steps]


def test_signals_use_their_own_stream_and_the_truth_is_recorded():
    base = _config(domain={"name": "feeding", "options": {"p_success": 0.7}})
    plain = build_session(parse_run_config(base)).run(seed=2)
    with_truth = build_session(parse_run_config({**base, "responder": {"name": "simulated_user", "options": {
        "true_user": {"lambda_g_factor": 1.0, "impact_factor": 1.0}}}})).run(seed=2)
    assert [s.__dict__ for s in plain.steps] == [s.__dict__ for s in with_truth.steps]
    off = build_session(parse_run_config({**base, "responder": {"name": "simulated_user", "options": {
        "true_user": {"lambda_g_factor": 2.0}}}})).run(seed=2)
    # the controller plans with the calibration: the same decisions, the person's own engagement
    assert [s.queries for s in off.steps] == [s.queries for s in plain.steps]
    assert any(abs(a.engagement - b.engagement) > 1e-3 for a, b in zip(off.steps, plain.steps))
    assert [e.mean for e in off.estimates] == pytest.approx([s.engagement for s in plain.steps])


def test_lapses_and_self_reports_reach_the_estimator_and_the_log():
    from empc_core.testing import EventRecorder

    cfg = parse_run_config(_config(estimator={"name": "particle", "options": {"particles": 200}},
                                   responder={"name": "simulated_user", "options": {
                                       "signals": {"lapse_scale": 1.0, "report_every": 2},
                                       "true_user": {"g0": 0.0}}},
                                   user={"g_des": 0.8, "tau_w": 1.0,
                                         "impacts": {"draw_points": 1.0, "shape_mcq": 0.5}}))
    rec = EventRecorder()
    session = build_session(cfg, extra_observers=[rec])
    result = session.run(seed=1)
    kinds = [e["event"] for e in rec.events]
    assert kinds.count("self_report") == 5
    answers = [e for e in rec.events if e["event"] == "answer"]
    assert any(not a["answered"] and a["reason"].startswith("lapse") for a in answers)
    assert all(not a["answered"] for a in answers if a["query"] == "shape_mcq" and a["t"] == 1)  # g = 0: always lapses
    ends = [e for e in rec.events if e["event"] == "step_end"]
    assert all("estimate" in e and e["estimate_lo"] <= e["estimate"] <= e["estimate_hi"] for e in ends)
    assert len(result.estimates) == 10 and result.profile["estimator"] == "particle"


def test_run_with_a_user_profile_writes_it_and_starts_from_it(tmp_path, capsys):
    from empc_core.cli import main

    path = tmp_path / "run.yaml"
    path.write_text(yaml.safe_dump(_config(estimator={"name": "particle", "options": {"particles": 100}},
                                           responder={"name": "simulated_user", "options": {"signals": {}}})))
    profile = tmp_path / "me.json"
    assert main(["run", str(path), "--quiet", "--user-profile", str(profile)]) == 0
    first = read_profile(profile)
    assert first["estimator"] == "particle" and len(first["lambda_g"]) == 100
    assert main(["run", str(path), "--quiet", "--user-profile", str(profile)]) == 0
    assert read_profile(profile) != first  # the second session went on from the first
    assert "wrote the user profile" in capsys.readouterr().out
