"""The pure-Python reference world and the fast engine, side by side: identical trajectories."""
import numpy as np
import pytest

from helpers import assert_engine_matches_reference, small


@pytest.mark.parametrize("variant, comm, extra", [
    ("rep_att", "noisy_sound", {"signal__queue": 5}),
    ("repeller", "ideal", {}),
    ("selective_attraction", "sound", {"signal__filter": "sliding", "signal__queue": 3}),
    ("global_detector", "ideal", {"controller__homing_rule": "full_or_empty_view"}),
    ("global_detector", "ideal", {"world__target_claims": True}),
])
def test_engine_matches_reference_step_by_step(variant, comm, extra):
    p = small(controller__variant=variant, signal__comm=comm, **extra)
    assert_engine_matches_reference(p, seed=3, steps=3000)


def test_controller_source_runs_without_numba_to_the_same_result():
    """A robot without numba (REPATT_NO_JIT=1) runs the same source as plain Python."""
    import json
    import os
    import subprocess
    import sys
    code = ("import json; from helpers import small; from sim_world.engine.reference import ReferenceWorld\n"
            "ref = ReferenceWorld(small(world__robots=5, world__targets=20, signal__comm='noisy_sound',"
            " signal__queue=4), seed=2)\n"
            "for _ in range(400): a = ref.step()\n"
            "print(json.dumps([a.tolist(), ref.state.mode.tolist()]))")
    outs = []
    for flag in ("1", "0"):
        env = dict(os.environ, REPATT_NO_JIT=flag,
                   PYTHONPATH=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                              timeout=300, check=True)
        outs.append(json.loads(proc.stdout))
    assert outs[0] == outs[1]


def test_crowded_swarm_through_the_grids_matches_reference():
    """80 robots in a 12 m arena: the engine's grids against the reference world's scan of every pair.

    The robot grid of the contacts, and the receiver grid of the sums (at least
    GRID_MIN_RECEIVERS receivers).
    """
    from repatt_ros.core.signals import GRID_MIN_RECEIVERS
    p = small(world__robots=80, world__size=12.0, world__targets=60, world__start_mode="uniform",
              world__distribution="uniform", controller__variant="rep_att", signal__comm="noisy_sound",
              signal__c_max=4.0, signal__queue=2)
    assert p.world.robots >= GRID_MIN_RECEIVERS
    assert_engine_matches_reference(p, seed=5, steps=200)


def test_robots_with_room_skip_the_contact_scan_and_still_match_the_reference():
    """A robot's room among the robots (its contact scan measures it) skips later scans, bit-exactly.

    40 robots in a 15 m arena for 1,500 steps: robots bump into robots, and most moves of a
    robot in the open are made on a known room (rc_room > 0 and the new position within it).
    """
    from sim_world.engine.reference import ReferenceWorld
    from sim_world.engine.simulation import Simulation
    p = small(world__robots=40, world__size=15.0, world__targets=60, world__start_mode="uniform",
              world__distribution="uniform", controller__variant="random_walk")
    sim = Simulation(p, seed=4)
    ref = ReferenceWorld(p, seed=4)
    w = sim.world
    robot_bumps = known = 0
    for k in range(1, 1501):
        before = np.column_stack([w.px, w.py])
        sim.advance_to(k * sim.core.dt)
        a = ref.step()
        assert np.array_equal(a, np.column_stack([w.px, w.py, w.heading])), f"diverged at step {k}"
        known += int((w.rc_room > 0).sum())
        d = np.hypot(before[:, None, 0] - before[None, :, 0], before[:, None, 1] - before[None, :, 1])
        np.fill_diagonal(d, np.inf)
        robot_bumps += int((w.bumped & (d.min(axis=1) < 2 * sim.core.radius + 0.05)).sum())
    assert robot_bumps >= 10
    assert known > 0.5 * 40 * 1500
