"""Obstacles in the kinematic worlds (issue 31 items 1-3).

The engine and the reference world step for step on a scene with every shape; no robot
ever overlaps an obstacle; robots start and targets lie clear of them; a layout that
cannot place its targets and a bad shape are one line each, exit status 2 on the
command line; a bump on an obstacle reports its outward normal.
"""
import math
import subprocess
import sys

import numpy as np
import pytest

from helpers import small
from repatt_ros.core.params import load_params, ParamError
from repatt_ros.core.shapes import obstacle_rows
from sim_world.rules import nearest_obstacle

#: a box, a thick segment and a disc in a 12 m arena, clear of the nest's margin
EVERY_SHAPE = [{"box": [1.5, -2.5, 3.0, -1.0]}, {"segment": [-4.0, 1.5, -1.0, 3.5], "thickness": 0.3},
               {"disc": [2.5, 2.5, 0.6]}]


def every_shape(**extra):
    base = {"world__size": 12.0, "world__robots": 12, "world__targets": 40, "world__distribution": "uniform",
            "world__uniform_margin": 1.0, "world__obstacles": EVERY_SHAPE}
    return small(**{**base, **extra})


@pytest.mark.parametrize("variant, extra", [
    ("rep_att", {"signal__comm": "noisy_sound", "signal__queue": 5}),
    ("random_walk", {"world__start_mode": "uniform"}),
])
def test_engine_matches_reference_on_a_scene_with_every_shape(variant, extra):
    """Step for step, bit for bit; the run went through bumps on each shape and pick-ups."""
    from sim_world.engine.reference import ReferenceWorld
    from sim_world.engine.simulation import Simulation
    p = every_shape(controller__variant=variant, **extra)
    sim, ref = Simulation(p, seed=4), ReferenceWorld(p, seed=4)
    rows = sim.scenario.obstacles
    hit = set()
    picks = 0
    for k in range(1, 4001):
        sim.advance_to(k * sim.core.dt)
        a = ref.step()
        b = np.column_stack([sim.world.px, sim.world.py, sim.world.heading])
        assert np.array_equal(a, b), f"diverged at step {k}"
        assert ref.delivered == sim.delivered
        picks += int(sim.cmd.pickup.sum())
        for i in np.flatnonzero(sim.world.bumped):
            gap, o = nearest_obstacle(rows, sim.world.px[i], sim.world.py[i])
            if gap < sim.core.radius + 0.02:
                hit.add(int(rows[o, 0]))
    assert ref.on_ground.tolist() == sim.world.alive.tolist()
    assert hit == {0, 1, 2} and picks > 0        # bumps on a disc, a segment and a box


def test_no_robot_ever_overlaps_an_obstacle():
    from sim_world.engine.simulation import Simulation
    sim = Simulation(every_shape(controller__variant="random_walk", world__robots=24), seed=1)
    rows, r = sim.scenario.obstacles, sim.core.radius
    for k in range(1, 41):
        sim.advance_to(k * 5.0)
        gaps = [nearest_obstacle(rows, x, y)[0] for x, y in zip(sim.world.px, sim.world.py)]
        assert min(gaps) > r - 1e-9


def test_a_bump_on_a_box_face_reports_its_outward_normal():
    """One robot driving +x into the box's left face at x = 1.5 is refused with normal pi (-x)."""
    from sim_world.engine.simulation import Simulation
    p = every_shape(world__robots=1, world__targets=0, world__start_mode="pose", world__start_x=1.0,
                    world__start_y=-1.75, world__start_heading_deg=0.0, controller__p_base=0.0)
    sim = Simulation(p, seed=0)
    for k in range(1, 200):
        sim.advance_to(k * sim.core.dt)
        if sim.world.bumped[0]:
            break
    assert sim.world.bumped[0] and sim.world.bump_normal[0] == pytest.approx(math.pi)
    assert 1.5 - sim.world.px[0] >= sim.core.radius


@pytest.mark.parametrize("mode", ["rings", "annulus", "uniform"])
def test_robots_start_clear_of_the_obstacles(mode):
    """A box over the start rings' places: no robot starts on it, in any start mode."""
    from sim_world.scenario import build_scenario
    p = small(world__size=20.0, world__robots=40, world__start_mode=mode,
              world__obstacles=[{"box": [1.0, -1.0, 3.0, 1.0]}])
    scn = build_scenario(p, np.random.default_rng(0))
    assert scn.n_robots == 40
    gaps = [nearest_obstacle(scn.obstacles, x, y)[0] for x, y in zip(scn.robot_x, scn.robot_y)]
    assert min(gaps) >= p.robot.radius
    if mode == "rings":       # the places on the box were skipped, the others kept in order
        from sim_world.scenario import start_positions
        places = start_positions(80, p.world.nest_radius, p.robot.radius, p.world.start_spacing)
        on_box = np.array([nearest_obstacle(scn.obstacles, x, y)[0] < p.robot.radius for x, y in places])
        assert on_box[:40].any()
        assert np.array_equal(np.column_stack([scn.robot_x, scn.robot_y]), places[~on_box][:40])


def test_a_start_pose_on_an_obstacle_is_refused():
    from sim_world.scenario import build_scenario
    p = small(world__robots=1, world__start_mode="pose", world__start_x=2.0, world__start_y=0.0,
              world__obstacles=[{"disc": [2.2, 0.0, 0.3]}])
    with pytest.raises(ValueError, match=r"start pose \(2, 0\) m: the robot overlaps world.obstacles\[0\]"):
        build_scenario(p, np.random.default_rng(0))


@pytest.mark.parametrize("overrides", [
    {},                                                        # the committed world file's layout
    {"world.targets": 60},                                     # generated
    {"world.redraw_layout": True},                             # redrawn per run
    {"controller.pickup_margin": 0.3},                         # a larger pick-up reach
])
def test_targets_keep_a_pick_up_reach_clear_of_the_obstacles(overrides):
    """A wall across the cluster at 17 m: the targets on it move, the others stay where they were."""
    from sim_world.scenario import build_scenario
    wall = [{"segment": [17.0, -4.0, 17.0, 4.0], "thickness": 0.4}, {"box": [-18.0, -1.0, -16.0, 1.0]}]
    p = load_params(overrides={**overrides, "world.obstacles": wall})
    free = build_scenario(load_params(overrides=overrides), np.random.default_rng(0), seed=5)
    scn = build_scenario(p, np.random.default_rng(0), seed=5)
    reach = p.robot.radius + p.controller.pickup_margin
    gaps = np.array([nearest_obstacle(scn.obstacles, x, y)[0] for x, y in scn.targets])
    assert len(scn.targets) == len(free.targets) and gaps.min() >= reach
    moved = np.any(scn.targets != free.targets, axis=1)
    assert 0 < moved.sum() < len(moved) // 2
    assert f"{int(moved.sum())} targets moved clear of world.obstacles" in scn.layout_source
    free_gaps = np.array([nearest_obstacle(scn.obstacles, x, y)[0] for x, y in free.targets])
    assert np.array_equal(moved, free_gaps < reach)            # exactly the blocked ones moved


def test_a_layout_that_cannot_place_its_targets_says_so_in_one_line():
    from sim_world.scenario import build_scenario
    cover = [{"box": [12.0, -6.0, 22.0, 6.0]}, {"box": [-22.0, -6.0, -12.0, 6.0]}]
    p = load_params(overrides={"world.obstacles": cover})
    with pytest.raises(ValueError) as err:
        build_scenario(p, np.random.default_rng(0))
    text = str(err.value)
    assert len(text.splitlines()) == 1
    assert text.startswith("layout 'two_clusters' places 0 of 200 targets clear of world.obstacles")


def test_the_empty_list_is_the_paper_arena():
    from sim_world.scenario import build_scenario
    p = load_params()
    assert p.world.obstacles == []
    scn = build_scenario(p, np.random.default_rng(0))
    assert scn.shapes.shape == (0, 6) and scn.obstacles.shape == (0, 6)
    assert scn.layout_source == "world file two_clusters.json"


def test_bad_placements_are_one_line_each():
    bad = [{"box": [20, 20, 26, 24]}, {"disc": [3, 3, 1]}, {"disc": [0.6, 0, 0.2]}]
    with pytest.raises(ParamError) as err:
        load_params(overrides={"world.obstacles": bad})
    lines = str(err.value).splitlines()
    assert [line.split(" ")[0] for line in lines] == ["world.obstacles[0]", "world.obstacles[2]"]
    assert "outside the arena" in lines[0] and "of the nest's centre" in lines[1]
    # a smaller arena makes a good shape bad; a larger one a bad shape good
    assert load_params(overrides={"world.obstacles": bad[:1], "world.size": 60.0}).world.obstacles
    with pytest.raises(ParamError, match=r"world.obstacles\[0\] disc: reaches"):
        load_params(overrides={"world.obstacles": bad[1:2], "world.size": 7.0})


def test_the_command_line_refuses_bad_shapes_with_exit_status_2(tmp_path):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("world:\n  obstacles:\n    - {box: [3, 0, 1, 2]}\n    - {disc: [5, 5, 1]}\n"
                   "    - {segment: [1, 1, 2, 2]}\n")
    proc = subprocess.run([sys.executable, "-m", "sim_world.cli", "--config", str(cfg), "--json"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 2 and proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert lines[0].startswith("repatt-sim: error: world.obstacles[0] box: [3, 0, 1, 2] needs x0 < x1")
    assert lines[1].startswith("world.obstacles[2] segment: needs thickness; allowed: {box:")
    assert len(lines) == 2


def test_obstacle_rows_of_the_scenario_are_the_sources_then_the_shapes():
    from sim_world.scenario import build_scenario
    p = small(world__robots=1, world__targets=0, world__start_mode="pose", world__start_x=3.0,
              world__source_signal="repulsion", world__obstacles=[{"disc": [-5.0, -5.0, 0.5]}])
    scn = build_scenario(p, np.random.default_rng(0))
    assert scn.obstacles.tolist() == [[0.0, -1.5, 0.0, -1.5, 0.0, 0.093], [0.0, -5.0, -5.0, -5.0, -5.0, 0.5]]
    assert np.array_equal(scn.shapes, obstacle_rows(p.world.obstacles))


def test_the_engines_snapshot_draws_every_shape(tmp_path):
    """Each shape's area is filled in the obstacles' colour (#555555) at its place in the PNG."""
    from PIL import Image
    from sim_world.engine.simulation import Simulation
    from sim_world.snapshots import draw_snapshot

    def grey(params, name):
        png = draw_snapshot(Simulation(params, seed=0), tmp_path / name)
        rgb = np.asarray(Image.open(png).convert("RGB")).astype(int)
        return int((np.abs(rgb - 0x55).max(axis=2) < 8).sum())

    # the box alone is 1.5 x 1.5 m of a 12 m arena drawn ~550 px wide: ~1000 px
    assert grey(every_shape(world__targets=0), "shapes.png") > grey(small(world__size=12.0, world__targets=0),
                                                                    "empty.png") + 1000


def test_the_wall_scenario_puts_a_wall_between_the_nest_and_one_cluster():
    """config/scenarios/wall.yaml: the paper's layout untouched, the wall across the way to (17, 0)."""
    from repatt_ros.core.run_params import layered_params, scenario_file
    from sim_world.rules import any_blocked
    from sim_world.scenario import build_scenario
    p = layered_params([scenario_file("wall")])
    paper = layered_params([scenario_file("paper")])
    assert p.replace(world__obstacles=[], controller__homing_avoidance="straight") == paper
    scn = build_scenario(p, np.random.default_rng(0))
    assert scn.layout_source == "world file two_clusters.json"       # no target moved
    blocked = [any_blocked(scn.shapes, 0.0, 0.0, x, y) for x, y in scn.targets]
    assert sum(blocked[:100]) > 90 and not any(blocked[100:])        # the cluster at bearing 0 only


def test_the_wall_experiment_has_its_eight_cells():
    from repatt_ros.tools.experiments.definitions import load_experiment
    exp = load_experiment("wall_obstacles")
    cells = exp.cells()
    assert len(cells) == 8 and exp.repetitions == 30
    walls = {c.key: exp.params(c).world.obstacles for c in cells}
    assert sum(bool(w) for w in walls.values()) == 4
    assert {exp.params(c).controller.homing_avoidance for c in cells} == {"straight", "follow"}
