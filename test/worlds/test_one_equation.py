"""Each equation exists once: every world hears and turns through the same functions.

Hearing goes through ``repatt_ros.core.signals``, turning through
``repatt_ros.core.policy.turn_probability``.

A grep for the text of an equation is fooled by rewriting it; this test is not.  In a
fresh interpreter without numba (``REPATT_NO_JIT=1``: the core is then plain Python,
and a call looks its callee up by name at call time) the public functions are
replaced by *sentinels* (constants no real model gives: 1024 per linear source, 4096
per sound source, +0.5 for the noise of a reading, P_t = 0.3125) in every loaded module of the
project, before the worlds are imported and again after.  Then the fast engine
(:class:`sim_world.engine.simulation.Simulation`), the reference world and the pybullet
world run a few steps with robots broadcasting, and the intensities they report must
be exactly the sentinels' sums over the broadcasting sources; a world with its own copy
of eq 1, 4, 5 or 2 would report the real model's numbers instead.  The same for the
turn probability in the engine, the reference world and
:class:`repatt_ros.core.robot_controller.RobotController` (what the ROS controller node
and ``repatt-replay check`` run).

The file is also the child's script: ``python test_one_equation.py MODE`` prints JSON.
"""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
import functools
import importlib
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

S_LIN = 1024.0      # linear_amplitude's sentinel (eq 1 gives at most 1)
S_SND = 4096.0      # sound_amplitude's sentinel (eq 4 gives at most a0 + ambient, about 189)
NOISE_ADD = 0.5     # noisy_amplitude's sentinel adds this (eq 5 multiplies)
S_PT = 0.3125       # turn_probability's sentinel (P_b = 0.0025, times or over 10)
SENSE_REP, SENSE_ATT = 1000.0, 2000.0   # sense_intensities' sentinel: robot i reads these + i

BASE = {"world.robots": 8, "world.targets": 40, "world.size": 20.0}
#: name -> overrides; each exercises another path of sense_intensities
CONFIGS = {
    "ideal_cut_at_c_max": {"signal.comm": "ideal", "controller.variant": "repeller", "signal.c_max": 1.0},
    "sound_with_a_source": {"signal.comm": "sound", "controller.variant": "rep_att",
                            "world.source_signal": "attraction"},
    "noisy_sound_literal": {"signal.comm": "noisy_sound", "controller.variant": "repeller",
                            "signal.c_max": 1.2},
    "noisy_sound_physical": {"signal.comm": "noisy_sound", "controller.variant": "repeller",
                             "signal.sound_model": "physical", "world.source_signal": "repulsion"},
}
ENGINE_STEPS, REFERENCE_STEPS, BULLET_STEPS = 12, 12, 3
WORLDS = ("repatt_ros.core.robot_controller", "sim_world.bullet.world", "sim_world.engine.reference",
          "sim_world.engine.simulation")


# --- the child ---------------------------------------------------------------------------

def _replace_everywhere(replacements: dict) -> None:
    """Replace every original function in the loaded repatt_ros / sim_world modules by its sentinel.

    Every module attribute that *is* an original (``replacements``: id(original) -> sentinel).
    """
    for name, mod in list(sys.modules.items()):
        if mod is None or name.split(".")[0] not in ("repatt_ros", "sim_world"):
            continue
        for attr, value in list(vars(mod).items()):
            if id(value) in replacements and callable(value):
                setattr(mod, attr, replacements[id(value)])


def _sentinels(mode: str) -> dict:
    from repatt_ros.core import policy, signals

    def linear_amplitude(d, c_max):
        return S_LIN

    def sound_amplitude(d, a0, alpha, ambient):
        return S_SND

    def noisy_amplitude(amplitude, z, noise_std):
        return amplitude + NOISE_ADD

    def noisy_total(total, sum_sq, z, noise_std):
        return total + NOISE_ADD

    def sense_intensities(rx, ry, ex, ey, e_on, skip_self, p, rng, out, scratch=None):
        out[:, 0] = SENSE_REP + np.arange(rx.shape[0])
        out[:, 1] = SENSE_ATT + np.arange(rx.shape[0])

    def turn_probability(grad_rep, grad_att, p):
        return S_PT

    pairs = {"amplitudes": [(signals.linear_amplitude, linear_amplitude),
                            (signals.sound_amplitude, sound_amplitude),
                            (signals.noisy_amplitude, noisy_amplitude),
                            (signals.noisy_total, noisy_total)],
             "sense": [(signals.sense_intensities, sense_intensities)],
             "turn": [(policy.turn_probability, turn_probability)]}[mode]
    return {id(orig): new for orig, new in pairs}


def _emitters(x, y, speaker, sources):
    """Emitter table of one reading.

    The robots at (x, y) with ``speaker`` [n, 2], then the static ``sources`` [s, 3] (x, y, type).
    """
    s = len(sources)
    ex = np.concatenate([np.asarray(x, float), np.asarray(sources, float).reshape(s, 3)[:, 0]])
    ey = np.concatenate([np.asarray(y, float), np.asarray(sources, float).reshape(s, 3)[:, 1]])
    on = np.zeros((len(ex), 2), dtype=bool)
    on[:len(x)] = np.asarray(speaker, bool).reshape(len(x), 2)
    for q in range(s):
        on[len(x) + q, int(sources[q][2])] = True
    return ex, ey, on


def _record(out: list, intensity, x, y, speaker, sources) -> None:
    ex, ey, on = _emitters(x, y, speaker, sources)
    out.append({"intensity": np.asarray(intensity, float).tolist(), "x": list(map(float, x)),
                "y": list(map(float, y)), "ex": ex.tolist(), "ey": ey.tolist(), "on": on.tolist()})


def _run_worlds(params, mode: str) -> dict:
    """Return the readings (and P_t values) of the three worlds under ``params``."""
    from repatt_ros.core.policy import make_command
    from repatt_ros.core.robot_controller import RobotController
    from sim_world.bullet.world import BulletWorld
    from sim_world.engine.reference import ReferenceWorld
    from sim_world.engine.simulation import Simulation

    got = {"engine": [], "reference": [], "bullet": [], "pt": {"engine": [], "reference": [], "robot": []}}
    sim = Simulation(params, seed=3)
    for _ in range(ENGINE_STEPS):
        speaker = sim.cmd.speaker.copy()    # what the world broadcasts at the next reading
        sim.advance_to((sim.steps + 1) * sim.core.dt)
        _record(got["engine"], sim.obs.intensity, sim.obs.x, sim.obs.y, speaker, sim.scenario.sources)
        got["pt"]["engine"] += sim.cmd.turn_probability.tolist()
    ref = ReferenceWorld(params, seed=3)
    for _ in range(REFERENCE_STEPS):
        speaker = ref.cmd.speaker.copy()
        ref.step()
        _record(got["reference"], ref.obs.intensity, ref.obs.x, ref.obs.y, speaker, ref.sources)
        got["pt"]["reference"] += ref.cmd.turn_probability.tolist()
    with BulletWorld(params, seed=3) as world:
        cmd = make_command(world.n_robots)
        cmd.linear[:] = 0.3
        cmd.speaker[::2, 0] = True      # every other robot repulsion, every third attraction
        cmd.speaker[::3, 1] = True
        for _ in range(BULLET_STEPS):
            world.step(cmd)
            obs = world.observe()
            _record(got["bullet"], obs.intensity, obs.x, obs.y, cmd.speaker, world.scenario.sources)
    robot = RobotController(params, seed=3, robot_id=0)
    for k in range(20):
        robot.set_mic(repulsion=0.1 * k, attraction=0.05 * k)
        robot.step(0.1 * k, 0.0, 0.0)
        got["pt"]["robot"].append(float(robot.cmd.turn_probability[0]))
    return got


def child(mode: str) -> dict:
    """Install the sentinels of ``mode``, import the worlds, run every config."""
    from repatt_ros.core import jit
    assert not jit.HAVE_NUMBA, "the child must run without numba (REPATT_NO_JIT=1)"
    from repatt_ros.core.params import load_params
    replacements = _sentinels(mode)
    _replace_everywhere(replacements)
    for name in WORLDS:             # the worlds and the robot, after the sentinels
        importlib.import_module(name)
    _replace_everywhere(replacements)
    configs = CONFIGS if mode == "amplitudes" else {"ideal_cut_at_c_max": CONFIGS["ideal_cut_at_c_max"]}
    return {name: _run_worlds(load_params(overrides={**BASE, **over}), mode)
            for name, over in configs.items()}


# --- the parent ----------------------------------------------------------------------------

def _run_child(mode: str) -> dict:
    env = dict(os.environ, REPATT_NO_JIT="1")
    proc = subprocess.run([sys.executable, __file__, mode], env=env, capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout)


@pytest.fixture(scope="module")
def runs():
    pytest.importorskip("pybullet")
    modes = ("amplitudes", "sense", "turn")
    with ThreadPoolExecutor(max_workers=2) as pool:
        return dict(zip(modes, pool.map(_run_child, modes)))


@functools.lru_cache(maxsize=None)
def _signal(config: str):
    from repatt_ros.core.params import load_params
    return load_params(overrides={**BASE, **CONFIGS[config]}).signal


def _sentinel_sum(reading: dict, i: int, k: int, config: str) -> float:
    """Return what robot ``i`` must read on type ``k`` if every world goes through signals.py."""
    s = _signal(config)
    noisy = s.comm == "noisy_sound"
    sound = s.comm != "ideal"
    physical = sound and s.sound_model == "physical"
    count = 0
    for j, (ex, ey, on) in enumerate(zip(reading["ex"], reading["ey"], reading["on"])):
        if on[k] and j != i:
            dx, dy = ex - reading["x"][i], ey - reading["y"][i]
            count += physical or math.sqrt(dx * dx + dy * dy) <= s.c_max
    if physical:
        total = s.ambient + count * S_SND
        return total + NOISE_ADD if noisy else total
    total = count * (S_SND if sound else S_LIN)
    return total + NOISE_ADD if noisy and count else total   # eq 5 summed: once per reading


@pytest.mark.parametrize("world", ["engine", "reference", "bullet"])
@pytest.mark.parametrize("config", list(CONFIGS))
def test_every_world_hears_through_the_amplitudes_of_signals_py(runs, config, world):
    readings = runs["amplitudes"][config][world]
    heard, silent = 0, 0
    for step, r in enumerate(readings):
        for i in range(len(r["x"])):
            for k in range(2):
                want = _sentinel_sum(r, i, k, config)
                assert r["intensity"][i][k] == want, (config, world, step, i, k)
                heard += want > 0
                silent += want == 0
    assert heard > 0    # sources were heard (the comparison is not 0 == 0)
    if "c_max" in CONFIGS[config]:
        assert silent > 0   # and some were out of range: the cut-off is signals.py's too


@pytest.mark.parametrize("world", ["engine", "reference", "bullet"])
def test_every_world_sums_through_sense_intensities(runs, world):
    readings = runs["sense"]["ideal_cut_at_c_max"][world]
    assert readings
    for r in readings:
        n = len(r["x"])
        assert r["intensity"] == [[SENSE_REP + i, SENSE_ATT + i] for i in range(n)]


@pytest.mark.parametrize("who", ["engine", "reference", "robot"])
def test_every_controller_turns_with_turn_probability(runs, who):
    """The engine, the reference world and RobotController (the ROS node, replay) use P_t."""
    pts = runs["turn"]["ideal_cut_at_c_max"]["pt"][who]
    decided = [v for v in pts if not math.isnan(v)]
    assert decided, "no turn decision was taken"
    assert set(decided) == {S_PT}


def test_the_sentinels_are_no_real_value(defaults):
    """A world computing the real model could not hit the sentinels by chance."""
    s = defaults.signal
    assert S_LIN > 1.0 and S_SND > s.a0 + s.ambient
    assert 0.0 < S_PT < 1.0 and S_PT not in {defaults.controller.p_base * f for f in (1, 10, 0.1)}


if __name__ == "__main__":
    print(json.dumps(child(sys.argv[1])))
