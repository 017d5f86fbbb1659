"""The five target layouts and the committed world files."""
import numpy as np
import pytest

from repatt_ros.core.params import load_params
from sim_world.layouts import DISTRIBUTIONS, generate_layout, layout_for, load_world_file
from sim_world.scenario import build_scenario, start_positions


@pytest.mark.parametrize("dist", DISTRIBUTIONS)
def test_world_files_are_the_seeded_layouts(defaults, dist):
    data = load_world_file(dist)
    w = defaults.world
    again = generate_layout(dist, 200, 50.0, w.layout_seed, w.cluster_radius, w.cluster_distance,
                            w.uniform_margin, w.nest_radius)
    assert data["targets"].shape == (200, 2) and data["seed"] == w.layout_seed
    assert np.allclose(data["targets"], again, atol=1e-6)


def _clusters(points, n):
    bearings = [2 * np.pi * c / n for c in range(n)]
    centres = np.array([[17 * np.cos(b), 17 * np.sin(b)] for b in bearings])
    d = np.hypot(points[:, None, 0] - centres[None, :, 0], points[:, None, 1] - centres[None, :, 1])
    return d.min(axis=1), d.argmin(axis=1)


@pytest.mark.parametrize("dist, n", [("one_cluster", 1), ("two_clusters", 2), ("four_clusters", 4)])
def test_clusters_are_discs_of_3_m_at_17_m_split_evenly(dist, n):
    t = load_world_file(dist)["targets"]
    dmin, which = _clusters(t, n)
    assert dmin.max() <= 3.0 + 1e-6
    assert np.bincount(which, minlength=n).tolist() == [200 // n] * n


def test_uniform_keeps_clear_of_nest_and_walls():
    t = load_world_file("uniform")["targets"]
    assert np.abs(t).max() <= 25.0 - 2.0
    assert np.hypot(t[:, 0], t[:, 1]).min() >= 0.5 + 2.0
    # spread over the arena: every quadrant holds a fair share
    quads = np.bincount((t[:, 0] > 0).astype(int) * 2 + (t[:, 1] > 0).astype(int), minlength=4)
    assert quads.min() > 30


def test_half_cluster_is_100_uniform_plus_100_clustered():
    t = load_world_file("half_cluster")["targets"]
    dmin, _ = _clusters(t[100:], 1)
    assert dmin.max() <= 3.0 + 1e-6
    assert np.abs(t[:100]).max() <= 23.0 and np.hypot(*t[:100].T).min() >= 2.5


def test_100_m_world_keeps_the_same_positions(defaults):
    t50, src50 = layout_for(defaults.world)
    t100, src100 = layout_for(defaults.replace(world__size=100.0).world)
    assert np.array_equal(t50, t100) and "world file" in src50 and "world file" in src100


def test_redraw_per_repetition_and_small_worlds(defaults):
    redraw = defaults.replace(world__redraw_layout=True).world
    a, src = layout_for(redraw, seed=1)
    b, _ = layout_for(redraw, seed=2)
    assert src == "redrawn" and not np.array_equal(a, b)
    small, src = layout_for(defaults.replace(world__size=20.0, world__targets=40).world)
    assert src == "generated" and small.shape == (40, 2) and np.abs(small).max() <= 10.0


def test_start_positions_around_the_nest_without_overlap():
    pos = start_positions(36, 0.5, 0.177, 0.45)
    d = np.hypot(pos[:, None, 0] - pos[None, :, 0], pos[:, None, 1] - pos[None, :, 1])
    np.fill_diagonal(d, np.inf)
    assert d.min() >= 0.354
    assert np.hypot(pos[:, 0], pos[:, 1]).min() >= 0.5 + 0.177
    assert np.hypot(pos[:, 0], pos[:, 1]).max() < 3.0


def test_too_many_robots_for_the_world_is_an_error():
    p = load_params(overrides={"world.robots": 2000, "world.size": 10.0, "world.targets": 10})
    with pytest.raises(ValueError, match="do not fit"):
        build_scenario(p, np.random.default_rng(0))
