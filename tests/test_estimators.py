"""Engagement estimators and the simulated user's signals: values worked by hand, invariants."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from empc_core.config import parse_run_config
from empc_core.domain import InteractionType, QuerySet
from empc_core.errors import ConfigError
from empc_core.estimators import (AnswerSignal, EstimatorContext, OpenLoopEstimator, ParticleEstimator, ParticleOptions,
                                  read_profile, write_profile)
from empc_core.models import EngagementParams, OpenLoopEngagement
from empc_core.models.observation import (ObservationOptions, log_lik_report, median_response_time, p_correct,
                                          p_lapse)
from empc_core.runner import build_session
from empc_core.session import Session

PARAMS = EngagementParams(1 / 60, 30.0, 0.1)
HARD = InteractionType("draw", 2, 2, 1.0, frozenset({"skewer"}), "points")
EASY = InteractionType("mcq", 1, 1, 0.5, frozenset(), "choice")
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
    # what the filter never writes is refused, naming it: a value that is not finite, a K(q) outside [0, 1],
    # a missing key
    for key, change, message in (
            ("lambda_g", lambda v: [float("nan")] + v[1:], r"lambda_g holds a value that is not a finite number \(nan\)"),
            ("weights", lambda v: [float("inf")] + v[1:], r"weights holds a value that is not a finite number \(inf\)"),
            ("impacts", lambda v: [[5.0] + v[0][1:]] + v[1:], r"impacts must lie in \[0, 1\] .*, got 5$")):
        with pytest.raises(ConfigError, match="estimator state: " + message):
            ParticleEstimator(ParticleOptions(particles=100),
                              EstimatorContext(PARAMS, QUERIES, profile={**profile, key: change(profile[key])}))
    with pytest.raises(ConfigError, match="^estimator state: not the particle filter's: it has no 'impacts'$"):
        ParticleEstimator(ParticleOptions(particles=100), EstimatorContext(
            PARAMS, QUERIES, profile={k: v for k, v in profile.items() if k != "impacts"}))


def test_a_share_of_the_particles_is_the_calibration():
    pf = _filter(particles=1000, calibration_prior=0.3)
    cal = pf.calibrated
    assert cal.sum() == 300 and pf.calibration_share == pytest.approx(0.3)
    assert np.all(np.exp(pf.log_lambda[cal]) == pytest.approx(PARAMS.lambda_g, rel=1e-12))
    assert np.all(pf.impacts[cal] == np.array([1.0, 0.5]))
    # the alternative's particles are all off the calibration: its density is 0 there
    z_lambda = np.abs(pf.log_lambda[~cal] - math.log(PARAMS.lambda_g)) / 0.5
    z_easy = np.abs(pf.impacts[~cal, 1] - 0.5) / 0.3
    assert np.min(np.hypot(z_lambda, z_easy)) > 0.0
    assert _filter(particles=100, calibration_prior=0.0).calibrated.sum() == 0


def test_the_nonlocal_alternative_by_its_radius():
    # z = r·u with r ~ chi_{d+2}: E|z|² = d + 2; near the calibration almost no mass, where a
    # normal alternative (r ~ chi_d) keeps P(|z| < 0.5) = P(chi²_3 < 0.25) ≈ 0.031
    pf = _filter(particles=10)
    z = pf._deviations(20000, 3)
    r2 = (z**2).sum(axis=1)
    assert r2.mean() == pytest.approx(5.0, abs=0.1)
    assert np.mean(r2 < 0.25) < 0.005
    normal = _filter(particles=10, alternative="normal")._deviations(20000, 3)
    assert np.mean((normal**2).sum(axis=1) < 0.25) == pytest.approx(0.031, abs=0.005)


def test_the_calibrations_particles_keep_it_through_resampling():
    pf = _filter(particles=400)
    before = pf.log_lambda.copy(), pf.impacts.copy()
    ol = OpenLoopEngagement(PARAMS)
    resampled = []
    original = pf._resample
    pf._resample = lambda w: (resampled.append(1), original(w))
    for t in range(1, 13):  # the calibration's own engagement reported: the wrong parameters lose weight
        pf.observe_answer(AnswerSignal(t, EASY, True, None, None, 4, False))
        ol.observe(t, EASY.impact)
        pf.observe_report(t, ol.value(t))
    assert resampled
    cal = pf.calibrated
    assert cal.any() and (~cal).any()
    assert np.all(np.exp(pf.log_lambda[cal]) == pytest.approx(PARAMS.lambda_g, rel=1e-12))
    assert np.all(pf.impacts[cal] == np.array([1.0, 0.5]))
    assert not np.isin(pf.impacts[~cal, 1], before[1][:, 1]).all()  # the alternative's were jittered


def test_the_plan_is_the_calibration_while_it_holds_more_than_half_the_weight():
    pf = _filter(particles=200)
    cal = pf.calibrated
    for share in (0.6, 0.51):
        pf.log_w = np.log(np.where(cal, share / cal.sum(), (1 - share) / (~cal).sum()))
        plan = pf.planning()
        assert plan.step_decay == pytest.approx(PARAMS.step_decay, rel=1e-12)
        assert plan.impacts == {"draw": 1.0, "mcq": 0.5}
        mean = ParticleEstimator(ParticleOptions(particles=200, plan_with="mean"), EstimatorContext(PARAMS, QUERIES, seed=3))
        mean.log_w = pf.log_w
        assert mean.planning().impacts["mcq"] != 0.5  # the mean moves with the alternative's weight
    # with less than half, the median leaves the calibration once the alternative's weight lies
    # more than half on one side of it (here: every alternative with a slower decay than calibrated)
    slower = ~cal & (pf.log_lambda < math.log(PARAMS.lambda_g))
    pf.log_w = np.log(np.where(cal, 0.4 / cal.sum(), np.where(slower, 0.6 / slower.sum(), 1e-300)))
    plan = pf.planning()
    assert plan.step_decay > PARAMS.step_decay


def test_the_evidence_favours_a_right_calibration_and_leaves_a_wrong_one():
    def share(factor: float) -> float:
        cfg = parse_run_config(_config(
            task={"steps": 30}, estimator={"name": "particle", "options": {"particles": 400}},
            domain={"name": "feeding", "options": {"p_success": 0.8}},
            responder={"name": "simulated_user", "options": {
                "signals": {"report_every": 5},
                "true_user": {"lambda_g_factor": factor, "impact_factor": factor, "g0_range": [0.0, 0.4]}}}))
        session = build_session(cfg)
        shares = []
        for seed in range(4):
            p = session.run(seed=seed).profile
            w = np.array(p["weights"])
            shares.append(float(w[np.array(p["calibrated"])].sum()))
        return float(np.mean(shares))

    assert share(1.0) > 0.6  # from the prior's 0.5
    assert share(0.5) < 0.1


def test_a_profile_without_the_calibration_flags_loads_as_the_alternatives():
    pf = _filter(particles=50)
    profile = pf.profile()
    assert profile["calibrated"] == pf.calibrated.tolist()
    again = ParticleEstimator(ParticleOptions(particles=50), EstimatorContext(PARAMS, QUERIES, profile=profile, seed=2))
    assert again.calibrated.tolist() == profile["calibrated"]
    older = {k: v for k, v in profile.items() if k != "calibrated"}
    assert not ParticleEstimator(ParticleOptions(particles=50),
                                 EstimatorContext(PARAMS, QUERIES, profile=older)).calibrated.any()
    with pytest.raises(ConfigError, match="calibrated"):
        ParticleEstimator(ParticleOptions(particles=50),
                          EstimatorContext(PARAMS, QUERIES, profile={**profile, "calibrated": [True]}))


def test_open_loop_estimator_is_the_paper_model():
    est = OpenLoopEstimator(PARAMS)
    est.observe(2, 1.0)
    e = est.estimate(4)
    assert e.mean == est.value(4) == e.lo == e.hi and e.sd == 0.0


def _config(**sections) -> dict:
    cfg = {"domain": {"name": "feeding"}, "user": {"impacts": {"draw_points": 1.0, "shape_mcq": 0.5}}}
    cfg.update(sections)
    return cfg


def test_the_true_state_is_refused_with_a_real_person():
    for name in ("true_state",):
        cfg = parse_run_config(_config(estimator={"name": name}, responder={"name": "tablet"}), "run.yaml")
        with pytest.raises(ConfigError) as err:
            build_session(cfg, "run.yaml")
        msg = str(err.value)
        assert f"run.yaml: estimator.name: '{name}'" in msg and "'tablet'" in msg and msg.endswith("open_loop, particle")


def test_the_true_state_estimator_saves_its_name():
    base = _config(domain={"name": "feeding", "options": {"p_success": 0.7}},
                   responder={"name": "simulated_user", "options": {"true_user": {"lambda_g_factor": 2.0}}})
    new = build_session(parse_run_config({**base, "estimator": {"name": "true_state"}})).run(seed=3)
    assert new.profile == {"estimator": "true_state"}


def test_estimator_errors_name_the_file_key_value_and_what_is_allowed():
    cfg = parse_run_config(_config(estimator={"name": "kalman"}), "run.yaml")
    with pytest.raises(ConfigError, match=r"run.yaml: estimator.name: unknown estimator 'kalman'; registered estimators: "
                                          r"open_loop, particle, true_state"):
        build_session(cfg, "run.yaml")
    cfg = parse_run_config(_config(estimator={"name": "particle", "options": {"particles": 3}}), "run.yaml")
    with pytest.raises(ConfigError, match=r"run.yaml: estimator.options.particles: .*10.*\(got 3\)"):
        build_session(cfg, "run.yaml")
    with pytest.raises(ConfigError, match=r"run.yaml: estimator.options: estimator 'true_state' takes no options"):
        build_session(parse_run_config(_config(estimator={"name": "true_state", "options": {"x": 1}}), "run.yaml"),
                      "run.yaml")


def test_the_default_estimator_and_the_registered_open_loop_give_the_same_run():
    base = _config(domain={"name": "feeding", "options": {"p_success": 0.7}})
    one = build_session(parse_run_config(base)).run(seed=4)
    two = build_session(parse_run_config({**base, "estimator": {"name": "open_loop"}})).run(seed=4)
    assert [s.__dict__ for s in one.steps] == [s.__dict__ for s in two.steps]
    s = build_session(parse_run_config(base))
    with pytest.warns(FutureWarning, match=r"Session\(engagement_estimator=f\) is deprecated and goes in 1\.0\.0: use Session\(estimator=f\)"):
        legacy = Session(s.domain, s.policy, s.responder, s.task, s.user, s.engagement_params, s.workload_model,
                         engagement_estimator=OpenLoopEngagement)
    assert [r.__dict__ for r in legacy.run(seed=4).steps] == [r.__dict__ for r in one.steps]
    bare = Session(s.domain, s.policy, s.responder, s.task, s.user, s.engagement_params, s.workload_model)
    assert [r.__dict__ for r in bare.run(seed=4).steps] == [r.__dict__ for r in one.steps]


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


def test_run_with_an_estimator_state_writes_it_and_starts_from_it(tmp_path, capsys):
    from empc_core.cli import main

    path = tmp_path / "run.yaml"
    path.write_text(yaml.safe_dump(_config(estimator={"name": "particle", "options": {"particles": 100}},
                                           responder={"name": "simulated_user", "options": {"signals": {}}})))
    profile = tmp_path / "me.json"
    assert main(["run", str(path), "--quiet", "--estimator-state", str(profile)]) == 0
    first = read_profile(profile)
    assert first["estimator"] == "particle" and len(first["lambda_g"]) == 100
    assert main(["run", str(path), "--quiet", "--estimator-state", str(profile)]) == 0
    assert read_profile(profile) != first  # the second session went on from the first
    assert "wrote the estimator's state" in capsys.readouterr().out


def test_the_former_names_of_the_targets_and_the_estimator_state_still_work_with_a_warning():
    import empc_core.session as session_module

    with pytest.warns(FutureWarning, match="empc_core.session.UserProfile is deprecated and goes in 1.0.0: use empc_core.session.UserTargets"):
        assert session_module.UserProfile is session_module.UserTargets
    s = build_session(parse_run_config(_config(domain={"name": "feeding", "options": {"p_success": 0.7}})))
    with pytest.warns(FutureWarning, match="Session.user_profile is deprecated and goes in 1.0.0: use Session.estimator_state"):
        s.user_profile = {"estimator": "x"}
    assert s.estimator_state == {"estimator": "x"}
    with pytest.warns(FutureWarning, match=r"Session\(user_profile=\.\.\.\) is deprecated and goes in 1\.0\.0: use Session\(estimator_state=\.\.\.\)"):
        old = Session(s.domain, s.policy, s.responder, s.task, s.user, s.engagement_params, s.workload_model,
                      user_profile={"estimator": "y"})
    assert old.estimator_state == {"estimator": "y"}


def test_the_planning_medians_and_the_estimates_quantiles_are_each_quantitys_own():
    # the stacked medians, and the estimate that reuses g_{t_k}'s order at the step of an answer,
    # give the very numbers of a weighted quantile of each quantity alone, through answers,
    # reports and resamplings
    from empc_core.estimators.particle import _weighted_quantiles

    pf = _filter(particles=300)
    signals = [AnswerSignal(1, HARD, True, 9.0, True), AnswerSignal(2, EASY, True, 2.0, False, 4, True),
               AnswerSignal(4, EASY, False, could_lapse=True), AnswerSignal(6, HARD, True, 30.0, False)]
    checked = 0
    for t in range(1, 12):
        for s in signals:
            if s.t == t:
                pf.observe_answer(s)
        if t % 2:
            pf.observe_report(t, 0.2 + 0.05 * t)
        w = pf.weights
        own = [_weighted_quantiles(x, w, (0.5,))[0] for x in (pf._decay(1), *pf.impacts.T, pf.g_tk)]
        model = pf.planning()
        assert [model.step_decay, *model.impacts.values(), model.state.g_tk] == [
            own[0], *[min(1.0, max(0.0, k)) for k in own[1:-1]], min(1.0, max(0.0, own[-1]))]
        est = pf.estimate(t)
        assert (est.lo, est.hi) == tuple(_weighted_quantiles(pf.particles_at(t), w, (0.05, 0.95)))
        checked += t == pf.t_k
    assert checked >= 3  # (steps where the estimate reused the order)


def test_the_weighted_quantile_is_the_first_particle_whose_running_weight_reaches_q():
    # the definition, one particle at a time in the stable order of x (ties by their index),
    # against the vectorised one, with ties (clipped values) and a q beyond the total by rounding
    from empc_core.estimators.particle import _weighted_quantiles

    def by_hand(x, w, q):
        total = 0.0
        ranked = sorted(range(len(x)), key=lambda i: (x[i], i))
        for i in ranked:
            total += w[i]
            if total >= q:
                return x[i]
        return x[ranked[-1]]

    rng = np.random.default_rng(5)
    for n in (1, 2, 7, 300):
        for _ in range(20):
            x = np.clip(rng.normal(0.5, 0.4, n), 0.0, 1.0)
            w = rng.random(n) ** 3
            w /= w.sum()
            qs = np.array([0.0, 0.05, 0.5, 0.95, 1.0, 1.5])
            assert _weighted_quantiles(x, w, qs) == [by_hand(x.tolist(), w.tolist(), q) for q in qs]



def test_the_planning_models_clip_to_the_unit_interval_is_numpys():
    # np.clip keeps -0.0 and NaN as they are (its maximum and minimum keep their first operand
    # when the two are equal or it is NaN): the planning model's numbers are numpy's exactly
    from empc_core.estimators.particle import _clip01

    for x in (-0.0, 0.0, -1e-300, 5e-324, 0.5, 1.0, float(np.nextafter(1.0, 2.0)), 2.0, -3.0, math.inf, -math.inf,
              math.nan):
        want, got = float(np.clip(x, 0.0, 1.0)), _clip01(x)
        assert (math.isnan(want) and math.isnan(got)) or (
            want == got and math.copysign(1.0, want) == math.copysign(1.0, got)), x
