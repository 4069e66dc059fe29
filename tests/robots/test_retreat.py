"""The retreat from where a stopped motion left the arm (``retreat_from_stop``): nothing when
that is unknown or home, else ``plan_retreat`` from the joint positions clipped into the limits."""

import numpy as np

from empc_core.robots import retreat_from_stop
from empc_core.robots.chain import Joint, KinematicChain

HOME = np.array([0.0, 0.5])


def planar() -> KinematicChain:
    """Two revolute z joints (limits ±2.5 rad, 1 and 2 rad/s), links 1 m and 0.5 m."""
    return KinematicChain([Joint("j0", "l0", "l1", (0, 0, 0), lower=-2.5, upper=2.5, velocity=1.0),
                           Joint("j1", "l1", "l2", (1.0, 0, 0), lower=-2.5, upper=2.5, velocity=2.0),
                           Joint("end", "l2", "tip", (0.5, 0, 0), kind="fixed")])


def test_no_retreat_when_where_the_arm_is_is_unknown_or_home():
    chain = planar()
    assert retreat_from_stop(chain, None, HOME, (0.0, 0.0, 0.1)) is None
    assert retreat_from_stop(chain, tuple(HOME + 5e-7), HOME, (0.0, 0.0, 0.1)) is None  # within 1e-6 rad
    assert retreat_from_stop(chain, tuple(HOME + 5e-7), HOME, (0.0, 0.0, 0.0), home_tolerance=1e-7) is not None


def test_the_retreat_starts_from_the_clipped_positions_and_ends_home():
    chain = planar()
    given = []

    def offset(q):
        given.append(np.array(q))
        return 0.0, 0.0, 0.0  # no straight move: the joint move home alone

    plan = retreat_from_stop(chain, (3.0, -1.0), HOME, offset, dt=0.02)
    np.testing.assert_array_equal(given[0], [2.5, -1.0])  # 3.0 rad clipped to the upper limit
    assert plan.ok and [phase for phase, _ in plan.segments] == ["home"]
    home = dict(plan.segments)["home"]
    np.testing.assert_allclose(home.positions[0], [2.5, -1.0])
    np.testing.assert_allclose(home.positions[-1], HOME)
