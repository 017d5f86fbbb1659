"""The pure-Python reference world and the fast engine, side by side: identical trajectories."""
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
