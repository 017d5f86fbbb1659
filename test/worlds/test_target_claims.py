"""world.target_claims (a reading of the Global Detector): robots in index order claim targets.

Two robots beside each other, two targets ahead of them, both nearer the first target:
without claims both see it; with claims the second sees the other one.  The same in the
fast engine, the reference world and the pybullet world; a full or processing robot
claims nothing; another variant (finite view) ignores the option.
"""
import numpy as np
import pytest

from helpers import small
from repatt_ros.core.params import load_params


def _params(claims, variant="global_detector"):
    return small(controller__variant=variant, world__robots=2, world__targets=2, world__size=10.0,
                 world__target_claims=claims)


def _place_engine(sim):
    w = sim.world
    w.px[:] = [0.0, 0.4]
    w.py[:] = [-2.0, -2.0]
    w.tx[:] = [0.2, 3.0]          # target 0 is the nearer one for both robots
    w.ty[:] = [2.0, 2.0]


def _observe_engine(p, carried=(0, 0), processing=(False, False)):
    from sim_world.engine import kernels
    from sim_world.engine.simulation import Simulation
    sim = Simulation(p, seed=1)
    _place_engine(sim)
    sim.world.carried[:] = carried
    sim.world.processing[:] = processing
    kernels.observe_targets(sim.world, sim.obs, p.core())
    return [(sim.obs.target_x[i], sim.obs.target_y[i]) for i in range(2)], sim.obs.n_seen.tolist(), sim


@pytest.mark.parametrize("claims, second", [(False, (0.2, 2.0)), (True, (3.0, 2.0))])
def test_engine_second_robot_sees_the_other_target_only_with_claims(claims, second):
    seen, n_seen, sim = _observe_engine(_params(claims))
    assert seen[0] == (0.2, 2.0) and seen[1] == second
    assert n_seen == ([2, 2] if not claims else [2, 1])
    assert sim.world.alive.all()                  # the claims hid the target for one step only


def test_a_full_or_processing_robot_claims_nothing():
    p = _params(True)
    cap = p.controller.capacity
    for carried, processing in (((cap, 0), (False, False)), ((0, 0), (True, False))):
        seen, _, _ = _observe_engine(p, carried, processing)
        assert seen[1] == (0.2, 2.0)


def test_other_variants_ignore_the_option():
    p = _params(True, variant="rep_att")
    assert p.world.target_claims and not p.core().target_claims


def test_reference_world_applies_the_claims():
    from sim_world.engine.reference import ReferenceWorld
    for claims, second in ((False, 0.2), (True, 3.0)):
        ref = ReferenceWorld(_params(claims), seed=1)
        ref.x[:] = [0.0, 0.4]
        ref.y[:] = [-2.0, -2.0]
        ref.tx[:] = [0.2, 3.0]
        ref.ty[:] = [2.0, 2.0]
        ref._observe()
        assert ref.obs.target_x[0] == 0.2 and ref.obs.target_x[1] == second


def test_bullet_world_applies_the_claims():
    pytest.importorskip("pybullet")
    from sim_world.bullet.world import BulletWorld
    for claims, second in ((False, [0]), (True, [1])):
        p = load_params(overrides={"controller.variant": "global_detector", "world.robots": 2,
                                   "world.targets": 2, "world.size": 10.0, "world.target_claims": claims})
        with BulletWorld(p, seed=1) as w:
            w.target_xy[:] = [[0.2, 2.0], [3.0, 2.0]]
            x, y, yaw = np.array([0.0, 0.4]), np.array([-2.0, -2.0]), np.zeros(2)
            _, ids = w._claimed(*w._visible_targets(x, y, yaw))
            assert ids[0].tolist()[:1] == [0] and ids[1].tolist()[:1] == second
            assert len(ids[1]) == (2 if not claims else 1)


def test_claims_change_a_global_detector_run():
    from sim_world.engine.simulation import Simulation
    p = small(controller__variant="global_detector")
    a = Simulation(p, seed=4).run()
    b = Simulation(p.replace(world__target_claims=True), seed=4).run()
    assert a.t90 != b.t90 and not b.censored
