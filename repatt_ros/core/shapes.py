"""Obstacle shapes of ``world.obstacles``: the schema's check of each shape and the world's rows.

A shape is one mapping in the arena's frame (metres, the nest at the origin):

============================================ =================================================
``{box: [x0, y0, x1, y1]}``                  an axis-aligned box, ``x0 < x1``, ``y0 < y1``
``{segment: [x0, y0, x1, y1], thickness: T}`` a thick segment: the points within ``T / 2`` of
                                             the segment between its two (distinct) ends, the
                                             ends rounded
``{disc: [x, y, r]}``                        a disc of radius ``r > 0``
============================================ =================================================

:func:`check_shape` is the per-shape check of the schema's entry (finite numbers, the
shape's own conditions; :class:`repatt_ros.core.spec.Spec` with ``item``);
:func:`placement_problems` the check against the rest of the world (inside the arena, the
nest and its margin clear: ``world.nest_radius`` plus a robot's diameter).  Each problem
is one line naming the shape's index, its key and what is allowed.

The worlds see a shape as one row of :func:`obstacle_rows` (float ``[o, 6]``: code, four
numbers, the inflation): a *core* (a point, a segment or a box) and the distance around
it that still belongs to the shape; the geometry and the contact rule are in
:mod:`sim_world.rules`; :func:`closest_point` (compiled, the rules inline it) is the one
piece of geometry both share.
"""
from __future__ import annotations

import math
from typing import Any, Mapping

from repatt_ros.core.jit import njit

#: codes of the shapes in an obstacle row (column 0)
SHAPE_DISC = 0
SHAPE_SEGMENT = 1
SHAPE_BOX = 2
#: shape key -> (names of its numbers, its further keys)
SHAPES = {"box": (("x0", "y0", "x1", "y1"), ()),
          "segment": (("x0", "y0", "x1", "y1"), ("thickness",)),
          "disc": (("x", "y", "r"), ())}
#: what a shape may be, in words (every problem's line ends with it)
ALLOWED = ("allowed: {box: [x0, y0, x1, y1]} with x0 < x1 and y0 < y1, "
           "{segment: [x0, y0, x1, y1], thickness: T} with distinct ends and T > 0, "
           "{disc: [x, y, r]} with r > 0 (finite numbers, metres)")


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def shape_problem(value: Any) -> tuple[str, str]:
    """Return ``(shape key, what is wrong)`` of one shape; what is wrong is ``""`` for a good shape."""
    if not isinstance(value, Mapping):
        return "", f"{value!r} is not a mapping"
    kinds = [k for k in value if k in SHAPES]
    if len(kinds) != 1:
        return "", (f"{dict(value)!r} names {'no' if not kinds else 'more than one'} shape "
                    f"({', '.join(SHAPES)})")
    kind = kinds[0]
    names, extra = SHAPES[kind]
    unknown = [k for k in value if k != kind and k not in extra]
    if unknown:
        return kind, f"unknown key {unknown[0]!r} (a {kind} takes {', '.join((kind,) + extra)})"
    nums = value[kind]
    if not isinstance(nums, (list, tuple)) or len(nums) != len(names) or not all(map(_number, nums)):
        return kind, f"{nums!r} is not {len(names)} finite numbers [{', '.join(names)}]"
    for key in extra:
        if key not in value:
            return kind, f"needs {key}"
        if not _number(value[key]) or value[key] <= 0:
            return kind, f"{key} {value[key]!r} is not a finite number > 0"
    if kind == "box" and not (nums[0] < nums[2] and nums[1] < nums[3]):
        return kind, f"{list(nums)!r} needs x0 < x1 and y0 < y1"
    if kind == "segment" and nums[0] == nums[2] and nums[1] == nums[3]:
        return kind, f"{list(nums)!r} needs two distinct ends"
    if kind == "disc" and nums[2] <= 0:
        return kind, f"radius {nums[2]!r} is not > 0"
    return kind, ""


def check_shape(value: Any) -> dict:
    """Return one shape in its canonical form (floats), or raise ValueError saying what is wrong.

    The message is the problem alone; :class:`repatt_ros.core.spec.Spec` adds the key, the
    index and :data:`ALLOWED`.
    """
    kind, problem = shape_problem(value)
    if problem:
        raise ValueError(f"{kind + ': ' if kind else ''}{problem}")
    out = {kind: [float(v) for v in value[kind]]}
    for key in SHAPES[kind][1]:
        out[key] = float(value[key])
    return out


@njit(inline="always")
def closest_point(code, x0, y0, x1, y1, x, y):
    """Return the point (m) of an obstacle row's core nearest (x, y).

    ``code``: the row's shape code (:data:`SHAPE_DISC`, ...); a disc's core is its centre
    (x0, y0), a segment's the segment (x0, y0)-(x1, y1), a box's the box [x0, x1] x [y0, y1]
    (a point inside is its own).
    """
    if code == SHAPE_DISC:
        return x0, y0
    if code == SHAPE_BOX:
        return min(max(x, x0), x1), min(max(y, y0), y1)
    ux = x1 - x0
    uy = y1 - y0
    t = ((x - x0) * ux + (y - y0) * uy) / (ux * ux + uy * uy)
    t = min(max(t, 0.0), 1.0)
    return x0 + t * ux, y0 + t * uy


def _core(shape: Mapping) -> tuple[int, tuple[float, float, float, float], float]:
    """(code, core numbers x0 y0 x1 y1, inflation m) of a canonical shape."""
    if "box" in shape:
        return SHAPE_BOX, tuple(shape["box"]), 0.0
    if "segment" in shape:
        return SHAPE_SEGMENT, tuple(shape["segment"]), 0.5 * shape["thickness"]
    x, y, r = shape["disc"]
    return SHAPE_DISC, (x, y, x, y), r


def bounds(shape: Mapping) -> tuple[float, float, float, float]:
    """(x min, y min, x max, y max) of a canonical shape, m."""
    _, (x0, y0, x1, y1), e = _core(shape)
    return min(x0, x1) - e, min(y0, y1) - e, max(x0, x1) + e, max(y0, y1) + e


def distance_to(shape: Mapping, x: float, y: float) -> float:
    """Distance (m) from (x, y) to a canonical shape (0 inside it)."""
    code, (x0, y0, x1, y1), e = _core(shape)
    qx, qy = getattr(closest_point, "py_func", closest_point)(code, x0, y0, x1, y1, x, y)
    return max(0.0, math.hypot(x - qx, y - qy) - e)


def placement_problems(key: str, shapes, half_x: float, half_y: float, nest_radius: float,
                       robot_radius: float) -> list[str]:
    """Return one line per shape of ``shapes`` (canonical) outside the arena or over the nest.

    Inside the arena: the shape within ``|x| <= half_x``, ``|y| <= half_y`` (touching a wall
    is allowed); the nest: the shape at least ``nest_radius + 2 robot_radius`` from the
    nest's centre (a robot fits between it and the nest).
    """
    out = []
    clear = nest_radius + 2.0 * robot_radius
    for i, shape in enumerate(shapes):
        kind = next(iter(shape))
        x0, y0, x1, y1 = bounds(shape)
        if x0 < -half_x - 1e-9 or x1 > half_x + 1e-9 or y0 < -half_y - 1e-9 or y1 > half_y + 1e-9:
            out.append(f"{key}[{i}] {kind}: reaches x {x0:g} .. {x1:g}, y {y0:g} .. {y1:g} m, outside the "
                       f"arena (|x| <= {half_x:g}, |y| <= {half_y:g} m); {ALLOWED}, inside the arena")
            continue
        d = distance_to(shape, 0.0, 0.0)
        if d < clear - 1e-9:
            out.append(f"{key}[{i}] {kind}: comes within {d:.3g} m of the nest's centre; keep it "
                       f"{clear:g} m clear (world.nest_radius {nest_radius:g} + a robot's diameter "
                       f"{2.0 * robot_radius:g}); {ALLOWED}, clear of the nest")
    return out


def obstacle_rows(shapes):
    """Return the world's rows of canonical ``shapes``: float [o, 6] (code, x0, y0, x1, y1, inflation).

    A disc is the point (x, y) (``x1, y1`` repeat it) inflated by r; a segment its ends
    inflated by half its thickness; a box its corners, inflated by 0.
    """
    import numpy as np  # lazy: the parameter loading imports this module without numpy's cost
    rows = np.zeros((len(shapes), 6))
    for i, shape in enumerate(shapes):
        code, core, e = _core(shape)
        rows[i] = (code, *core, e)
    return rows
