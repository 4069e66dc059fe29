"""A simulated person who is not their calibration: ``true_user.person_spread`` (docs/model.md)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from empc_core.models import EngagementParams
from empc_core.responders import SimulatedUser, SimulatedUserOptions

CAL = EngagementParams(1 / 60, 30.0, 0.2)
QUERIES = [SimpleNamespace(name="draw_points", impact=1.0), SimpleNamespace(name="shape_mcq", impact=0.5)]


def _truth(person=None, run_seed=7, **true_user):
    user = SimulatedUser(SimulatedUserOptions(true_user=true_user))
    user.reset(run_seed)
    if person is not None:
        user.person = person
    return user.true_engagement(CAL, QUERIES)


def test_without_a_spread_the_person_is_the_calibration_to_the_bit():
    t = _truth()
    assert t.params.lambda_g == CAL.lambda_g and t.impacts == {"draw_points": 1.0, "shape_mcq": 0.5}
    t = _truth(lambda_g_factor=1.1, impact_factor=1.1)
    assert t.params.lambda_g == CAL.lambda_g * 1.1 and t.impacts == {"draw_points": 1.0, "shape_mcq": 0.5 * 1.1}


def test_the_person_factors_are_mean_one_log_normal_with_the_stated_spread():
    user = SimulatedUser(SimulatedUserOptions(true_user={"person_spread": 0.2}))
    f = []
    for person in range(4000):
        user.person = person
        lam, k = user.person_factors(2)
        f.append([lam, *k])
    f = np.array(f)
    assert np.all(f > 0)
    # mean one (calibrated on average), log-sd 0.2, the three factors independent
    assert f.mean(axis=0) == pytest.approx([1.0, 1.0, 1.0], abs=0.015)
    assert np.log(f).std(axis=0) == pytest.approx([0.2, 0.2, 0.2], abs=0.01)
    assert abs(np.corrcoef(np.log(f).T)[0, 1]) < 0.05
    # by hand: exp(σ z − σ²/2) of the stream (persona seed 0, person 5, 3)
    z = np.random.default_rng([0, 5, 3]).standard_normal(3)
    user.person = 5
    lam, k = user.person_factors(2)
    assert [lam, *k] == list(np.exp(0.2 * z - 0.02))


def test_one_person_is_the_same_over_runs_and_others_differ():
    a = _truth(person=3, run_seed=1, person_spread=0.2)
    b = _truth(person=3, run_seed=10001, person_spread=0.2, g0_range=[0.0, 0.4])  # another session, a g_0 drawn
    c = _truth(person=4, run_seed=1, person_spread=0.2)
    assert a.params.lambda_g == b.params.lambda_g and a.impacts == b.impacts
    assert a.params.lambda_g != c.params.lambda_g and a.impacts != c.impacts
    # the calibration times f times the person's factor, K clipped to [0, 1]
    user = SimulatedUser(SimulatedUserOptions(true_user={"person_spread": 0.2}))
    user.person = 3
    lam, k = user.person_factors(2)
    d = _truth(person=3, person_spread=0.2, lambda_g_factor=2.0, impact_factor=2.0)
    assert d.params.lambda_g == CAL.lambda_g * 2.0 * lam
    assert d.impacts == {"draw_points": min(1.0, 1.0 * k[0]), "shape_mcq": min(1.0, 1.0 * k[1])}
    # without a person the run's seed names them
    assert _truth(run_seed=1, person_spread=0.2).impacts != _truth(run_seed=2, person_spread=0.2).impacts


def test_a_bad_spread_is_refused_by_name():
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match="person_spread"):
        SimulatedUserOptions(true_user={"person_spread": -0.1})
