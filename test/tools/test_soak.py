"""scripts/soak.py refuses a run its faults do not fit in, and names a writer stop that never came.

Found: ``--robots 2 --sim-minutes 1 --kills 1`` spun at 100 % CPU forever (the fault
schedule drew times in a window too short for them), and with ``--kills 0`` the report
said "the queue held it" of a writer stop that never happened.
"""
import importlib.util
from pathlib import Path
import random
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("soak", ROOT / "scripts" / "soak.py")
soak = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(soak)


def test_a_run_too_short_for_its_faults_is_refused_in_one_line_without_starting():
    res = subprocess.run([sys.executable, str(ROOT / "scripts" / "soak.py"), "--robots", "2",
                          "--sim-minutes", "1", "--kills", "1", "--workdir", "/nonexistent/soak"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    last = res.stderr.strip().splitlines()[-1]
    assert "--sim-minutes 1 leaves no room for 1 kill(s)" in last
    assert f"--sim-minutes >= {soak.min_sim_minutes(1):g}" in last


def test_the_shortest_allowed_run_fits_its_faults():
    for kills in (0, 1, 5, 12):
        sim_s = soak.min_sim_minutes(kills) * 60.0
        times = soak._schedule(random.Random(3), kills, sim_s)
        assert len(times) == kills + 1
        assert times[0] >= soak.FIRST_FAULT_S and times[-1] <= 0.92 * sim_s
        assert all(b - a >= soak.FAULT_SPACING_S for a, b in zip(times, times[1:]))
    with pytest.raises(ValueError, match="do not fit"):
        soak._schedule(random.Random(3), 1, 60.0)


def test_the_schedule_of_a_roomy_run_is_the_committed_one():
    """The default run's draws are unchanged (the committed soak's fault moments)."""
    rng = random.Random(1)
    lo, hi = soak.FIRST_FAULT_S, 30 * 60.0 * 0.92
    while True:          # the draw loop as it was before the window check
        expected = sorted(rng.uniform(lo, hi) for _ in range(13))
        if all(b - a >= soak.FAULT_SPACING_S for a, b in zip(expected, expected[1:])):
            break
    assert soak._schedule(random.Random(1), 12, 30 * 60.0) == expected


def test_the_writer_stop_outcome_names_a_stop_that_never_happened():
    assert soak.writer_stop_outcome([], {}).startswith("no writer stop happened")
    stop = [{"kind": "writer_stop"}]
    assert soak.writer_stop_outcome(stop, {}) == "the queue held it (the run never waited)"
    assert soak.writer_stop_outcome(stop, {"waits": 2, "waited_s": 3.5, "longest_wait_s": 2.0}) \
        .startswith("the run waited: 2 time(s), 3.5 s in all")
