"""The obstacles of world.obstacles as markers (issue 31 item 2): drawn and read back to the same rows."""
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("visualization_msgs")
from visualization_msgs.msg import Marker  # noqa: E402

from repatt_ros.core.params import load_params  # noqa: E402
from repatt_ros.core.shapes import check_shape, obstacle_rows  # noqa: E402
from repatt_ros.ros import markers  # noqa: E402
from repatt_ros.ros.wire import protocol  # noqa: E402

SHAPES = [{"box": [1.0, 2.0, 3.0, 2.5]}, {"segment": [-4.0, 1.0, -1.0, 5.0], "thickness": 0.3},
          {"disc": [2.0, -3.0, 0.4]}]


def test_marker_types_are_visualization_msgs():
    assert (markers.CUBE, markers.CYLINDER) == (Marker.CUBE, Marker.CYLINDER)


def test_obstacles_read_back_as_the_rows_they_came_from():
    rows = obstacle_rows([check_shape(s) for s in SHAPES])
    scn = SimpleNamespace(half_x=10.0, half_y=10.0, nest_radius=0.5, obstacle_xyr=[], shapes=rows)
    msg = markers.static_markers(SimpleNamespace(scenario=scn), protocol.stamp(0.0))
    by = {(m.ns, m.id): m for m in msg.markers}
    assert by[("obstacles", 0)].type == Marker.CUBE and by[("obstacles", 2)].type == Marker.CYLINDER
    assert by[("obstacles", 1)].scale.x == pytest.approx(5.0)          # the 3-4-5 segment's length
    assert {("obstacle_ends", 2), ("obstacle_ends", 3)} <= set(by)
    store = {}
    markers.apply_markers(store, msg)
    assert np.allclose(markers.obstacle_rows(store), rows)


def test_a_world_without_obstacles_has_no_obstacle_markers():
    from sim_world.bullet.world import BulletWorld
    world = BulletWorld(load_params(overrides=["world.robots=1", "world.targets=0"]))
    msg = markers.static_markers(world, protocol.stamp(0.0))
    assert not [m for m in msg.markers if m.ns.startswith("obstacle")]
    assert markers.obstacle_rows({}).shape == (0, 6)
