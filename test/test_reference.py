"""The pure-Python reference world and the fast engine, side by side: identical trajectories."""
import numpy as np
import pytest

from conftest import small
from sim_world.reference import ReferenceWorld
from sim_world.simulation import Simulation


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
    assert ref.on_ground == sim.world.alive.tolist()
    assert bumps > 0 and picks > 0    # the comparison went through contacts and pick-ups
