"""The pure-Python reference world and the fast engine, side by side: identical trajectories."""
import pytest

from helpers import assert_engine_matches_reference, small


@pytest.mark.parametrize("variant, comm, extra", [
    ("rep_att", "noisy_sound", {"signal__queue": 5}),
    ("repeller", "ideal", {}),
    ("selective_attraction", "sound", {"signal__filter": "sliding", "signal__queue": 3}),
    ("global_detector", "ideal", {"controller__homing_rule": "full_or_empty_view"}),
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
