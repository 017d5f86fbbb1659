"""The pure-Python reference world and the fast engine, side by side: identical trajectories."""
import numpy as np
import pytest

from helpers import small
from sim_world.engine.reference import ReferenceWorld
from sim_world.engine.simulation import Simulation


@pytest.mark.parametrize("variant, comm, extra", [
    ("rep_att", "noisy_sound", {"signal__queue": 5}),
    ("repeller", "ideal", {}),
    ("selective_attraction", "sound", {"signal__filter": "sliding", "signal__queue": 3}),
    ("global_detector", "ideal", {"controller__homing_rule": "full_or_empty_view"}),
])
def test_engine_matches_reference_step_by_step(variant, comm, extra):
    p = small(controller__variant=variant, signal__comm=comm, **extra)
    sim = Simulation(p, seed=3)
    ref = ReferenceWorld(p, seed=3)
    bumps = picks = 0
    for k in range(1, 3001):
        sim.advance_to(k * sim.core.dt)
        a = ref.step()
        b = np.column_stack([sim.world.px, sim.world.py, sim.world.heading])
        assert np.array_equal(a, b), f"diverged at step {k}"
        assert ref.delivered == sim.delivered
        bumps += int(sim.world.bumped.sum())
        picks += int(sim.cmd.pickup.sum())
    assert ref.on_ground.tolist() == sim.world.alive.tolist()
    assert bumps > 0 and picks > 0    # the comparison went through contacts and pick-ups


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
