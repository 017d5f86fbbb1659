"""The step loop's optional parts (sim_world.engine.optional, policy.follow_contact): None when off.

A World field or CoreParams field an option needs is None without the option, so the kernel
compiled for that type holds none of the option's code (the cold start); with the option it
is the option's array (or True).  The dispatch functions answer from the value in Python and
from the type compiled; the runs with the options are checked step for step against the
reference world in their own tests (test_obstacle_*.py, test_target_claims.py,
test_homing_avoidance.py).
"""
import pytest

from helpers import small
from repatt_ros.core.jit import HAVE_NUMBA
from repatt_ros.core.options import HOMING
from repatt_ros.core.policy import follow_contact, following, make_controller_state
from sim_world.engine import kernels
from sim_world.engine.simulation import Simulation

WALL = [{"segment": [-3.0, 2.0, 3.0, 2.0], "thickness": 0.3}, {"box": [1.5, -3.0, 2.5, -1.5]}]
BASE = {"world__size": 12.0, "world__robots": 4, "world__targets": 10, "world__distribution": "uniform",
        "world__uniform_margin": 1.0}


def _world(**over):
    return Simulation(small(**BASE, **over), seed=1).world


def test_each_optional_field_is_none_exactly_without_its_option():
    plain = _world()
    assert plain.blockers is None and plain.claims is None and plain.obstacles.shape == (0, 6)
    walls = _world(world__obstacles=WALL)
    assert walls.obstacles.shape == (2, 6) and walls.blockers is None and walls.claims is None
    for extra in ({"world__obstacles_block_sight": True}, {"world__obstacles_block_sound": True}):
        w = _world(world__obstacles=WALL, **extra)
        assert w.obstacles.shape == (2, 6) and w.blockers.shape == (2, 6)
    claims = _world(controller__variant="global_detector", world__target_claims=True)
    assert claims.claims is claims.claimed and claims.blockers is None
    # claims only with the Global Detector's infinite view (CoreParams.target_claims)
    assert _world(world__target_claims=True).claims is None
    assert small().core().follow_rule is None
    assert small(controller__homing_avoidance="follow").core().follow_rule is True


@pytest.mark.skipif(not HAVE_NUMBA, reason="the compiled types need numba")
def test_the_kernel_of_a_plain_world_is_compiled_for_none():
    import numba
    fields = dict(zip(kernels.World._fields, numba.typeof(_world()).types))
    assert fields["blockers"] == fields["claims"] == numba.types.none
    blocking = _world(world__obstacles=WALL, world__obstacles_block_sight=True)
    fields = dict(zip(kernels.World._fields, numba.typeof(blocking).types))
    assert fields["blockers"] == numba.types.float64[:, ::1] and fields["claims"] == numba.types.none
    p = small().core()
    assert numba.typeof(p).types[p._fields.index("follow_rule")] == numba.types.none


def test_without_the_follow_rule_a_bump_is_never_followed():
    p_none = small().core()
    s = make_controller_state(1, p_none.queue)
    s.mode[0] = HOMING
    assert follow_contact(s, 0, 1.0, 1.0, 0.0, p_none) is False
    assert s.follow_side[0] == 0 and not s.rotating[0]
    assert following(s, 0, 1.0, 1.0, 0.0, 1, p_none) == (-1, 0.0, 0.0, False)
