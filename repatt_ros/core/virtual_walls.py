"""Virtual walls from odometry: a rectangular arena in the ``odom`` frame (no rclpy).

SPEC experiment 5 runs one real robot in a 5 m x 3 m arena whose walls exist only
in its odometry.  :class:`VirtualWalls` is that rectangle (centre, size along x and
y, in m, odom frame) and the robot's disc radius.  The robot *touches* a wall when
its disc reaches it: the centre is within ``radius`` of the wall line, or beyond it.

What the wall gives the controller is a bump, as a real wall presses a bumper:
:meth:`VirtualWalls.bump` reports one when the robot touches a wall *and* its
heading points into it (as the fast engine reports a bump when a move is blocked),
with the obstacle's outward normal, i.e. the direction pointing back into the
arena, in the odom frame (rad, counter-clockwise from +x):

=========== ======================= =============
wall        touched when            normal
=========== ======================= =============
east (+x)   x + radius >= cx + sx/2  pi
west (-x)   x - radius <= cx - sx/2  0
north (+y)  y + radius >= cy + sy/2  -pi/2
south (-y)  y - radius <= cy - sy/2  pi/2
=========== ======================= =============

Pushing into two walls at a corner gives the normal of the corner, the sum of the
two unit normals (e.g. the north-east corner: -3 pi / 4).  A heading exactly along
a wall (cos = 0) does not push into it.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Mapping

#: controller_node parameter names (config/controller_node.yaml)
ENABLED = "virtual_walls"
CENTER_X, CENTER_Y = "virtual_walls_center_x", "virtual_walls_center_y"
SIZE_X, SIZE_Y = "virtual_walls_size_x", "virtual_walls_size_y"
PARAMETERS = (ENABLED, CENTER_X, CENTER_Y, SIZE_X, SIZE_Y)


@dataclass(frozen=True)
class VirtualWalls:
    """A rectangle of walls in odom: centre (m), full sizes along x and y (m), robot radius (m).

    No defaults here: the controller node's come from ``config/controller_node.yaml``
    (:func:`walls_from_settings`), the radius from ``robot.radius``.
    """

    center_x: float
    center_y: float
    size_x: float
    size_y: float
    radius: float

    def __post_init__(self):
        for name in ("center_x", "center_y", "size_x", "size_y", "radius"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"virtual walls: {name} = {value!r} is not a finite number")
            object.__setattr__(self, name, float(value))
        if self.radius < 0.0:
            raise ValueError(f"virtual walls: radius = {self.radius:g} m must be >= 0")
        for name in ("size_x", "size_y"):
            if not getattr(self, name) > 2.0 * self.radius:
                raise ValueError(f"virtual walls: {name} = {getattr(self, name):g} m must be > "
                                 f"2 * robot radius = {2.0 * self.radius:g} m")

    def touched(self, x: float, y: float) -> list[float]:
        """Return the normals (rad, odom) of the walls the disc at (x, y) touches or has passed."""
        hx, hy = 0.5 * self.size_x, 0.5 * self.size_y
        dx, dy, r = x - self.center_x, y - self.center_y, self.radius
        normals = []
        if dx + r >= hx:
            normals.append(math.pi)
        elif dx - r <= -hx:
            normals.append(0.0)
        if dy + r >= hy:
            normals.append(-0.5 * math.pi)
        elif dy - r <= -hy:
            normals.append(0.5 * math.pi)
        return normals

    def normal(self, x: float, y: float) -> float | None:
        """Outward normal of the obstacle (back into the arena) where the disc touches, else None."""
        return _combine(self.touched(x, y))

    def bump(self, x: float, y: float, heading: float) -> float | None:
        """Return the bump of a robot at (x, y) heading ``heading`` (rad), moving forward.

        The normal of the touched walls its heading points into, or None when it pushes into none.
        """
        return _combine([n for n in self.touched(x, y) if math.cos(heading - n) < -1e-12])

    def inside(self, x: float, y: float) -> bool:
        """Return True when the disc at (x, y) touches no wall."""
        return not self.touched(x, y)


def _combine(normals: list[float]) -> float | None:
    if not normals:
        return None
    if len(normals) == 1:
        return normals[0]
    return math.atan2(sum(math.sin(n) for n in normals), sum(math.cos(n) for n in normals))


def walls_from_settings(settings: Mapping, radius: float) -> VirtualWalls | None:
    """Return the walls the controller_node parameters ask for (None when ``virtual_walls`` is false).

    ``settings`` maps the names in :data:`PARAMETERS` to values; ``radius`` is robot.radius.
    A bad value raises ValueError naming the parameter.
    """
    enabled = settings[ENABLED]
    if not isinstance(enabled, bool):
        raise ValueError(f"{ENABLED}: {enabled!r} is not allowed; expected true or false")
    values = {}
    for key in (CENTER_X, CENTER_Y, SIZE_X, SIZE_Y):
        v = settings[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"{key}: {v!r} is not allowed; expected a finite number (m)")
        values[key] = float(v)
    for key in (SIZE_X, SIZE_Y):
        if not values[key] > 2.0 * radius:
            raise ValueError(f"{key}: {values[key]:g} is out of range; expected > 2 * robot.radius "
                             f"= {2.0 * radius:g} m")
    if not enabled:
        return None
    return VirtualWalls(values[CENTER_X], values[CENTER_Y], values[SIZE_X], values[SIZE_Y], radius)
