"""``/world/markers``: the arena as a visualization_msgs/MarkerArray (for Foxglove / RViz).

All markers are in the fixed frame ``world`` (:data:`repatt_ros.ros.wire.topics.WORLD_FRAME`,
the world frame of the simulation, nest at the origin, with which every robot's
``robot_<i>/odom`` coincides); sizes in m.  Namespaces: ``arena`` (LINE_STRIP of the
walls), ``nest`` (CYLINDER), ``sources`` (CYLINDER per static speaker), ``obstacles`` (one
per shape of ``world.obstacles``, id = its index: a disc a CYLINDER, a box a CUBE, a thick
segment a CUBE along it with its two round ends in ``obstacle_ends``, ids 2 id and 2 id + 1),
``targets`` (one
SPHERE_LIST of the ground targets) and ``robots`` (CYLINDER per robot, id = its index, at
the robot's pose in ``world``: position and heading, since there is no ``/tf`` to place
``robot_<i>/base_link``; coloured by its state with
:func:`repatt_ros.core.params.state_colors`).  :func:`world_markers` builds them (the world
node), :func:`static_markers` the arena, nest and sources alone (the transient-local
``/world/arena_markers``); :func:`apply_markers`, :func:`ground_targets`, :func:`arena_half_sizes` and
:func:`nest_disc`, :func:`obstacle_rows` read them back (``repatt-replay render``, on rclpy-free decoded
messages: importing this module loads no ROS package).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from repatt_ros.core.frames import quaternion_from_yaw, yaw_from_quaternion
from repatt_ros.core.policy import STATE_NAMES
from repatt_ros.core.shapes import SHAPE_BOX, SHAPE_DISC, SHAPE_SEGMENT
from repatt_ros.ros.wire.topics import WORLD_FRAME

if TYPE_CHECKING:
    from builtin_interfaces.msg import Time
    from visualization_msgs.msg import Marker, MarkerArray

#: visualization_msgs/Marker actions
ADD, DELETE, DELETEALL = 0, 2, 3
#: visualization_msgs/Marker types read back (:func:`obstacle_rows`)
CUBE, CYLINDER = 1, 3

#: RGBA (0..1) of the walls and the nest, of the static sound sources, of the ground targets
WALL_RGBA = (0.0, 0.0, 0.0, 1.0)
SOURCE_RGBA = (1.0, 0.5, 0.0, 1.0)
OBSTACLE_RGBA = (0.33, 0.33, 0.33, 1.0)
TARGET_RGBA = (0.84, 0.15, 0.16, 1.0)
#: line width of the walls, m
WALL_WIDTH = 0.1
#: nest disc height, m
NEST_HEIGHT = 0.02
#: static source cylinder height, m
SOURCE_HEIGHT = 0.3
#: obstacle height, m
OBSTACLE_HEIGHT = 0.3
#: target sphere diameter, m
TARGET_SIZE = 0.1
#: robot cylinder height, m
ROBOT_HEIGHT = 0.12


def marker(out: MarkerArray, time: Time, ns: str, mid: int, kind: int, rgba,
           x: float = 0.0, y: float = 0.0, z: float = 0.0,
           sx: float = 1.0, sy: float = 1.0, sz: float = 1.0) -> Marker:
    """Append an ADD marker at (x, y, z) m in ``world`` with scale (sx, sy, sz) m to ``out``."""
    from std_msgs.msg import ColorRGBA  # lazy: ROS message packages: repatt-replay reads markers ROS-free
    from visualization_msgs.msg import Marker
    m = Marker()
    m.header.stamp, m.header.frame_id = time, WORLD_FRAME
    m.ns, m.id, m.type, m.action = ns, mid, kind, ADD
    m.pose.position.x, m.pose.position.y, m.pose.position.z = float(x), float(y), float(z)
    m.pose.orientation.w = 1.0
    m.scale.x, m.scale.y, m.scale.z = float(sx), float(sy), float(sz)
    m.color = ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
    out.markers.append(m)
    return m


def static_markers(world, time: Time, out: MarkerArray | None = None) -> MarkerArray:
    """Return the markers that never change: arena, nest and sources.

    Of ``world`` (a :class:`sim_world.bullet.world.BulletWorld`), stamped ``time``, appended
    to ``out`` (default: a new MarkerArray).
    """
    from geometry_msgs.msg import Point  # lazy: ROS message packages (as marker)
    from visualization_msgs.msg import Marker, MarkerArray
    scn = world.scenario
    out = MarkerArray() if out is None else out
    arena = marker(out, time, "arena", 0, Marker.LINE_STRIP, WALL_RGBA, sx=WALL_WIDTH)
    hx, hy = scn.half_x, scn.half_y
    arena.points = [Point(x=float(px), y=float(py)) for px, py in
                    ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy), (-hx, -hy))]
    if scn.nest_radius > 0:
        marker(out, time, "nest", 0, Marker.CYLINDER, WALL_RGBA, z=NEST_HEIGHT / 2,
               sx=2 * scn.nest_radius, sy=2 * scn.nest_radius, sz=NEST_HEIGHT)
    for q, (ox, oy, r) in enumerate(scn.obstacle_xyr):
        marker(out, time, "sources", q, Marker.CYLINDER, SOURCE_RGBA, ox, oy, SOURCE_HEIGHT / 2,
               2 * r, 2 * r, SOURCE_HEIGHT)
    obstacle_markers(out, time, getattr(scn, "shapes", ()))
    return out


def obstacle_markers(out: MarkerArray, time: Time, rows) -> None:
    """Append the markers of obstacle rows (float [o, 6], :func:`repatt_ros.core.shapes.obstacle_rows`)."""
    from visualization_msgs.msg import Marker  # lazy: ROS message packages (as marker)
    h = OBSTACLE_HEIGHT
    for q, (code, x0, y0, x1, y1, e) in enumerate(np.asarray(rows, dtype=float).reshape(-1, 6)):
        if int(code) == SHAPE_DISC:
            marker(out, time, "obstacles", q, Marker.CYLINDER, OBSTACLE_RGBA, x0, y0, h / 2, 2 * e, 2 * e, h)
        elif int(code) == SHAPE_BOX:
            marker(out, time, "obstacles", q, Marker.CUBE, OBSTACLE_RGBA, (x0 + x1) / 2, (y0 + y1) / 2, h / 2,
                   x1 - x0, y1 - y0, h)
        else:
            m = marker(out, time, "obstacles", q, Marker.CUBE, OBSTACLE_RGBA, (x0 + x1) / 2, (y0 + y1) / 2,
                       h / 2, float(np.hypot(x1 - x0, y1 - y0)), 2 * e, h)
            yaw = float(np.arctan2(y1 - y0, x1 - x0))
            m.pose.orientation.z, m.pose.orientation.w = quaternion_from_yaw(yaw)
            for k, (cx, cy) in enumerate(((x0, y0), (x1, y1))):
                marker(out, time, "obstacle_ends", 2 * q + k, Marker.CYLINDER, OBSTACLE_RGBA, cx, cy, h / 2,
                       2 * e, 2 * e, h)


def world_markers(world, x, y, states, colors: dict, time: Time, yaw=None) -> MarkerArray:
    """Return every marker of ``world``, stamped ``time``.

    ``world``: a :class:`sim_world.bullet.world.BulletWorld` (its scenario, ground targets and
    robot radius); the robots at ``x``, ``y`` (float [n], m, world) heading ``yaw`` (float
    [n], rad; None: 0) in ``states`` (int [n], indices of STATE_NAMES) coloured by
    ``colors`` ({state name: (r, g, b, a)}).
    """
    from geometry_msgs.msg import Point  # lazy: ROS message packages (as marker)
    from visualization_msgs.msg import Marker
    out = static_markers(world, time)
    targets = marker(out, time, "targets", 0, Marker.SPHERE_LIST, TARGET_RGBA,
                     z=TARGET_SIZE / 2, sx=TARGET_SIZE, sy=TARGET_SIZE, sz=TARGET_SIZE)
    targets.points = [Point(x=float(tx), y=float(ty))
                      for tx, ty in world.target_xy[world.on_ground]]
    r = world.p.radius
    for i in range(world.n_robots):
        rgba = colors[STATE_NAMES[int(states[i])]]
        m = marker(out, time, "robots", i, Marker.CYLINDER, rgba, x[i], y[i], ROBOT_HEIGHT / 2,
                   2 * r, 2 * r, ROBOT_HEIGHT)
        if yaw is not None:
            m.pose.orientation.z, m.pose.orientation.w = quaternion_from_yaw(float(yaw[i]))
    return out


# ---------------------------------------------------------------------------- reading back
def apply_markers(store: dict, msg) -> None:
    """Update ``store`` ({(ns, id): marker}, the latest of each) with a MarkerArray ``msg``.

    ADD / MODIFY replace, DELETE removes one, DELETEALL every one of its ns (all: ns "").
    """
    for m in msg.markers:
        if m.action == DELETEALL:
            for key in [k for k in store if not m.ns or k[0] == m.ns]:
                del store[key]
        elif m.action == DELETE:
            store.pop((m.ns, m.id), None)
        else:
            store[(m.ns, m.id)] = m


def ground_targets(store: dict) -> np.ndarray | None:
    """Return float [k, 2]: x, y m in world of the ground targets (the "targets" marker), or None."""
    m = store.get(("targets", 0))
    if m is None:
        return None
    return np.array([(p.x, p.y) for p in m.points], dtype=float).reshape(-1, 2)


def arena_half_sizes(store: dict) -> tuple[float, float] | None:
    """(half_x, half_y) m of the walls (the "arena" LINE_STRIP), or None."""
    arena = next((m for (ns, _), m in store.items() if ns == "arena" and len(m.points)), None)
    if arena is None:
        return None
    xs = [p.x + arena.pose.position.x for p in arena.points]
    ys = [p.y + arena.pose.position.y for p in arena.points]
    return max(abs(min(xs)), abs(max(xs))), max(abs(min(ys)), abs(max(ys)))


def nest_disc(store: dict) -> tuple[float, tuple[float, float]] | None:
    """(radius m, (x, y) m in world) of the nest (the "nest" CYLINDER), or None."""
    nest = next((m for (ns, _), m in store.items() if ns == "nest"), None)
    if nest is None or not nest.scale.x > 0:
        return None
    return 0.5 * nest.scale.x, (nest.pose.position.x, nest.pose.position.y)


def obstacle_rows(store: dict) -> np.ndarray:
    """Return the obstacle rows (float [o, 6]) of the "obstacles" markers, in id order ([0, 6]: none).

    A CYLINDER is a disc, a CUBE with its two ``obstacle_ends`` a thick segment, another CUBE a box.
    """
    rows = []
    mine = sorted((k[1], v) for k, v in store.items() if k[0] == "obstacles")
    for q, m in mine:
        x, y, sx, sy = m.pose.position.x, m.pose.position.y, m.scale.x, m.scale.y
        if m.type == CYLINDER:
            rows.append((SHAPE_DISC, x, y, x, y, 0.5 * sx))
        elif ("obstacle_ends", 2 * q) in store:
            yaw = yaw_from_quaternion(m.pose.orientation.z, m.pose.orientation.w)
            dx, dy = 0.5 * sx * np.cos(yaw), 0.5 * sx * np.sin(yaw)
            rows.append((SHAPE_SEGMENT, x - dx, y - dy, x + dx, y + dy, 0.5 * sy))
        else:
            rows.append((SHAPE_BOX, x - 0.5 * sx, y - 0.5 * sy, x + 0.5 * sx, y + 0.5 * sy, 0.0))
    return np.array(rows, dtype=float).reshape(-1, 6)
