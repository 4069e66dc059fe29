"""Where the person looks as an engagement observation (off by default): the likelihood by hand,
the filter ignoring it unless asked, the session's gaze event, and nothing changed without it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from empc_core.config import parse_run_config
from empc_core.models.observation import ObservationOptions, log_lik_gaze, p_on_target
from empc_core.runner import build_session
from empc_core.testing import EventRecorder


def test_p_on_target_and_the_tempered_likelihood_by_hand():
    o = ObservationOptions()
    assert p_on_target(0.6, 0.6, o) == pytest.approx(0.8521)
    assert p_on_target(0.9, 0.6, o) == pytest.approx(0.8182 + (0.8521 - 0.8182) * math.exp(-0.5))
    assert p_on_target(-2.0, 0.6, o) == pytest.approx(0.8182, abs=1e-6)
    g = np.array([0.2, 0.6])
    p = 0.8182 + (0.8521 - 0.8182) * np.exp(-0.5 * ((g - 0.6) / 0.3) ** 2)
    full = 27 * np.log(p) + 3 * np.log(1 - p)
    assert log_lik_gaze(27, 30, g, 0.6, o) == pytest.approx(full * 10 / 30)  # at most 10 frames counted
    assert log_lik_gaze(9, 10, g, 0.6, o) == pytest.approx(9 * np.log(p) + np.log(1 - p))
    assert log_lik_gaze(0, 0, g, 0.6, o).tolist() == [0.0, 0.0]


def _run(signals, observation=None, steps=8):
    est = {"name": "particle", "options": {"particles": 200, **({"observation": observation} if observation else {})}}
    cfg = parse_run_config({"domain": {"name": "feeding", "options": {"model": "embodied"}}, "policy": {"name": "empc"},
                            "estimator": est, "task": {"steps": steps},
                            "responder": {"name": "simulated_user", "options": {"signals": signals}}}, "t")
    session = build_session(cfg, "t", extra_observers=[EventRecorder()])
    result = session.run(3)
    return result, session.observers[-1].events


def test_off_by_default_the_gaze_is_logged_but_not_weighed():
    plain, plain_events = _run({"report_every": 0})
    shown, events = _run({"report_every": 0, "gaze": True})
    gaze = [e for e in events if e["event"] == "gaze"]
    assert len(gaze) == len(shown.steps) and all(e["frames"] == 30 and 0 <= e["on_target"] <= 30 for e in gaze)
    assert not [e for e in plain_events if e["event"] == "gaze"]
    # the filter does not weigh it unless observation.gaze: its estimates are those of the run without
    assert [e.mean for e in shown.estimates] == [e.mean for e in plain.estimates]
    weighed, _ = _run({"report_every": 0, "gaze": True}, {"gaze": True, "report_every": 0})
    assert [e.mean for e in weighed.estimates] != [e.mean for e in plain.estimates]


def test_the_filter_moves_toward_g_des_when_every_frame_is_on_a_target():
    from empc_core.estimators.base import EstimatorContext
    from empc_core.estimators.particle import ParticleEstimator, ParticleOptions

    cfg = parse_run_config({"domain": {"name": "feeding", "options": {"model": "embodied"}}}, "t")
    session = build_session(cfg, "t")
    from empc_core.models import EngagementParams

    ctx = EstimatorContext(params=EngagementParams(cfg.engagement.lambda_g, cfg.engagement.seconds_per_step, 0.5),
                           queries=session.queries, seed=0)
    opts = ParticleOptions(particles=500, g0_sd=0.3,
                           observation=ObservationOptions(gaze=True, gaze_on_close=0.95, gaze_on_deviated=0.5))
    f = ParticleEstimator(opts, ctx)
    before = abs(f.value(0) - 0.9)
    spread = f.estimate(0).sd
    for _ in range(3):
        f.observe_gaze(0, 10, 10, g_des=0.9)
    assert abs(f.value(0) - 0.9) < before and f.estimate(0).sd < spread
    off = ParticleEstimator(ParticleOptions(particles=500, g0_sd=0.3), ctx)
    w = off.weights.copy()
    off.observe_gaze(0, 10, 10, g_des=0.9)
    assert np.array_equal(off.weights, w)
