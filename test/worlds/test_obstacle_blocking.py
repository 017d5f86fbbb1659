"""What obstacles block (issue 31 item 5): world.obstacles_block_sight and world.obstacles_block_sound.

Both off by default (the paper's sound model has no walls).  On: a target behind a wall is
not seen, a speaker behind a wall is not heard, in the rules, the engine and the reference
world (step for step) and the pybullet world; with nothing in the way the blocked sound
is the sound of repatt_ros.core.signals, draw for draw.
"""
import numpy as np
import pytest

from helpers import small
from repatt_ros.core.params import load_params
from repatt_ros.core.shapes import check_shape, obstacle_rows
from repatt_ros.core.signals import sense_intensities
from sim_world.rules import nearest_visible, nearest_within, sense_blocked

WALL = obstacle_rows([check_shape({"segment": [2.0, -3.0, 2.0, 3.0], "thickness": 0.2})])
NONE = np.zeros((0, 6))


def test_a_target_behind_a_wall_is_hidden():
    tx, ty = np.array([3.0, 1.0, 0.0]), np.array([0.0, 0.0, 2.5])
    ground = np.ones(3, dtype=np.bool_)
    assert nearest_within(tx, ty, ground, 0.0, 0.0, 5.0) == (3, 1)
    assert nearest_visible(tx, ty, ground, 0.0, 0.0, 5.0, NONE) == (3, 1)
    assert nearest_visible(tx, ty, ground, 0.0, 0.0, 5.0, WALL) == (2, 1)      # (3, 0) behind the wall
    assert nearest_visible(tx, ty, ground, 4.0, 0.0, 5.0, WALL) == (1, 0)      # from behind: only it


@pytest.mark.parametrize("overrides", [
    ["signal.comm=ideal"], ["signal.comm=sound"], ["signal.comm=noisy_sound"],
    ["signal.comm=noisy_sound", "signal.noise_kind=bound"],
    ["signal.comm=noisy_sound", "signal.sound_model=physical"]])
def test_with_nothing_in_the_way_the_blocked_sound_is_the_sound(overrides):
    p = load_params(overrides=overrides).core()
    rng = np.random.default_rng(5)
    rx, ry = rng.uniform(-10, 10, 30), rng.uniform(-10, 10, 30)
    ex, ey = np.concatenate([rx, [3.0]]), np.concatenate([ry, [-4.0]])
    e_on = rng.random((31, 2)) < 0.5
    a, b = np.zeros((30, 2)), np.zeros((30, 2))
    ra, rb = np.random.default_rng(1), np.random.default_rng(1)
    sense_intensities(rx, ry, ex, ey, e_on, True, p, ra, a)
    sense_blocked(rx, ry, ex, ey, e_on, True, p, rb, b, NONE)
    assert np.allclose(a, b, rtol=1e-12, atol=0.0)
    assert ra.random() == rb.random()                  # the same number of draws


def test_a_speaker_behind_a_wall_is_not_heard():
    p = load_params(overrides=["signal.comm=sound"]).core()
    rx, ry = np.array([0.0, 5.0]), np.array([0.0, 0.0])
    e_on = np.array([[True, False], [True, False]])
    out = np.zeros((2, 2))
    sense_blocked(rx, ry, rx.copy(), ry.copy(), e_on, True, p, np.random.default_rng(0), out, WALL)
    assert out.tolist() == [[0.0, 0.0], [0.0, 0.0]]
    sense_blocked(rx, ry, rx.copy(), ry.copy(), e_on, True, p, np.random.default_rng(0), out, NONE)
    assert out[0, 0] > 0 and out[1, 0] > 0


def test_both_are_off_by_default_and_off_without_obstacles():
    core = load_params().core()
    assert not core.block_sight and not core.block_sound
    assert not load_params(overrides=["world.obstacles_block_sight=true"]).core().block_sight
    on = load_params(overrides={"world.obstacles_block_sight": True, "world.obstacles_block_sound": True,
                                "world.obstacles": [{"box": [5, 5, 6, 6]}]}).core()
    assert on.block_sight and on.block_sound


@pytest.mark.parametrize("extra", [
    {"world__obstacles_block_sight": True},
    {"world__obstacles_block_sound": True, "signal__comm": "noisy_sound", "signal__queue": 4},
    {"world__obstacles_block_sight": True, "world__obstacles_block_sound": True,
     "controller__variant": "global_detector", "world__target_claims": True},
])
def test_engine_matches_reference_with_blocking(extra):
    from helpers import assert_engine_matches_reference
    wall = [{"segment": [-3.0, 2.0, 3.0, 2.0], "thickness": 0.3}, {"box": [1.5, -3.0, 2.5, -1.5]}]
    p = small(world__size=12.0, world__robots=12, world__targets=40, world__distribution="uniform",
              world__uniform_margin=1.0, world__obstacles=wall, **extra)
    assert_engine_matches_reference(p, seed=2, steps=2500)


def test_blocking_changes_what_the_engine_sees_and_hears():
    """Step 1 sees (n_seen), step 2 hears the speakers of step 1 (every Repeller robot broadcasts)."""
    from sim_world.engine.simulation import Simulation
    wall = [{"segment": [-3.0, 2.0, 3.0, 2.0], "thickness": 0.3}]
    base = {"world__size": 12.0, "world__robots": 12, "world__targets": 40, "world__distribution": "uniform",
            "world__uniform_margin": 1.0, "world__obstacles": wall, "signal__comm": "sound",
            "controller__variant": "repeller", "world__start_mode": "uniform"}
    runs = {}
    for name, extra in (("open", {}), ("sight", {"world__obstacles_block_sight": True}),
                        ("sound", {"world__obstacles_block_sound": True})):
        sim = Simulation(small(**base, **extra), seed=2)
        sim.advance_to(sim.core.dt)
        seen = sim.obs.n_seen.copy()
        sim.advance_to(2 * sim.core.dt)
        runs[name] = (seen, sim.obs.intensity[:, 0].copy())
    assert not np.array_equal(runs["open"][0], runs["sight"][0])
    assert (runs["sight"][0] <= runs["open"][0]).all()
    assert np.array_equal(runs["open"][0], runs["sound"][0])
    assert (runs["sound"][1] <= runs["open"][1] + 1e-9).all() and (runs["sound"][1] < runs["open"][1]).any()


def test_the_pybullet_world_hides_and_silences_behind_a_wall():
    from sim_world.bullet.world import BulletWorld
    over = {"world.robots": 1, "world.targets": 0, "world.start_mode": "pose", "world.start_x": 5.0,
            "world.start_y": -2.0, "world.source_signal": "repulsion", "world.source_x": 5.0,
            "world.source_y": 2.0, "signal.comm": "sound",
            "world.obstacles": [{"segment": [2.0, 0.0, 8.0, 0.0], "thickness": 0.2}]}
    seen = {}
    for block in (False, True):
        with BulletWorld(load_params(overrides={**over, "world.obstacles_block_sight": block,
                                                "world.obstacles_block_sound": block})) as w:
            w.target_xy = np.array([[5.0, 1.0], [6.0, -2.0]])
            w.on_ground = np.ones(2, dtype=bool)
            obs = w.observe()
            seen[block] = (obs.target_ids[0].tolist(), float(obs.intensity[0, 0]))
    assert seen[False][0] == [1, 0] and seen[True][0] == [1]
    assert seen[False][1] > 0 and seen[True][1] == 0.0
