"""The obstacle rules of sim_world.rules on hand-computed cases (issue 31 item 2).

The contact rule of each shape (box, thick segment, disc), its outward normal, the
disc row against the disc rule of the engine before the shapes, the sight and sound
line test, and the compiled rules against their Python source.
"""
import math

import numpy as np
import pytest

from repatt_ros.core.shapes import obstacle_rows, SHAPE_BOX, SHAPE_DISC, SHAPE_SEGMENT
from sim_world import rules
from sim_world.rules import any_blocked, clearance, closest_point, obstacle_contact, path_blocked

R = 0.177
BOX = (SHAPE_BOX, 1.0, -1.0, 2.0, 1.0, 0.0)           # x 1 .. 2, y -1 .. 1
SEG = (SHAPE_SEGMENT, 0.0, 2.0, 4.0, 2.0, 0.1)        # y = 2, x 0 .. 4, 0.2 m thick
DISC = (SHAPE_DISC, -2.0, 0.0, -2.0, 0.0, 0.5)


def test_rows_of_the_shapes():
    rows = obstacle_rows([{"box": [1.0, -1.0, 2.0, 1.0]}, {"segment": [0.0, 2.0, 4.0, 2.0], "thickness": 0.2},
                          {"disc": [-2.0, 0.0, 0.5]}])
    assert rows.tolist() == [list(map(float, BOX)), list(map(float, SEG)), list(map(float, DISC))]


@pytest.mark.parametrize("row, point, expect", [
    (BOX, (0.0, 0.5), (1.0, 0.5)), (BOX, (3.0, 3.0), (2.0, 1.0)), (BOX, (1.5, 0.0), (1.5, 0.0)),
    (SEG, (2.0, 3.0), (2.0, 2.0)), (SEG, (-1.0, 2.0), (0.0, 2.0)), (SEG, (5.0, 1.0), (4.0, 2.0)),
    (DISC, (7.0, 7.0), (-2.0, 0.0))])
def test_closest_point(row, point, expect):
    assert closest_point(row[0], *row[1:5], *point) == pytest.approx(expect)


@pytest.mark.parametrize("row, point, expect", [
    (BOX, (0.0, 0.0), 1.0), (BOX, (1.2, 0.0), -0.2), (SEG, (2.0, 2.5), 0.4), (DISC, (-2.0, 1.0), 0.5)])
def test_clearance(row, point, expect):
    assert clearance(row[0], *row[1:], *point) == pytest.approx(expect)


@pytest.mark.parametrize("row, start, end, blocked, normal", [
    (BOX, (0.80, 0.0), (0.83, 0.0), True, math.pi),          # into the box's left face: normal -x
    (BOX, (0.80, 0.0), (0.80, 0.03), False, 0.0),            # along the face: free
    (BOX, (0.80, 0.0), (0.77, 0.0), False, 0.0),             # away: free
    (BOX, (0.85, 1.12), (0.87, 1.11), True, math.atan2(0.12, -0.15)),  # at the corner (1, 1)
    (SEG, (2.0, 2.3), (2.0, 2.27), True, 0.5 * math.pi),     # onto the segment from above: normal +y
    (SEG, (2.0, 1.7), (2.0, 1.73), True, -0.5 * math.pi),    # from below
    (SEG, (4.3, 2.0), (4.27, 2.0), True, 0.0),               # onto its rounded end
    (SEG, (2.0, 2.5), (2.0, 2.47), False, 0.0),              # not yet in reach (0.1 + 0.177)
    (DISC, (-2.0, 0.7), (-2.0, 0.67), True, 0.5 * math.pi),
])
def test_contact_and_normal(row, start, end, blocked, normal):
    got, n = obstacle_contact(row[0], *row[1:], R, *start, *end)
    assert got == blocked
    assert n == pytest.approx(normal)


def test_a_disc_row_is_the_engines_disc_rule_bit_for_bit():
    """The rule the engine applied to the static source's disc before the shapes (8d8de9b)."""
    rng = np.random.default_rng(3)
    ox, oy, orad = -1.5, 0.0, 0.093
    for _ in range(2000):
        x, y = rng.uniform(-2.2, -0.8), rng.uniform(-0.7, 0.7)
        a = rng.uniform(-math.pi, math.pi)
        nx, ny = x + 0.015 * math.cos(a), y + 0.015 * math.sin(a)
        reach = orad + R
        d2_new = (nx - ox) * (nx - ox) + (ny - oy) * (ny - oy)
        old = d2_new < reach * reach and d2_new < (x - ox) * (x - ox) + (y - oy) * (y - oy)
        normal = math.atan2(y - oy, x - ox) if old else 0.0
        assert obstacle_contact(SHAPE_DISC, ox, oy, ox, oy, orad, R, x, y, nx, ny) == (old, normal)


@pytest.mark.parametrize("row, a, b, expect", [
    (BOX, (0.0, 0.0), (3.0, 0.0), True), (BOX, (0.0, 1.5), (3.0, 1.5), False),
    (BOX, (0.0, 1.0), (3.0, 1.0), False),                    # along an edge: not through it
    (BOX, (1.5, 3.0), (1.5, -3.0), True), (BOX, (0.0, 0.0), (0.9, 0.0), False),
    (SEG, (2.0, 0.0), (2.0, 4.0), True), (SEG, (5.0, 0.0), (5.0, 4.0), False),
    (SEG, (4.05, 0.0), (4.05, 4.0), True),                   # past the end, inside its rounding
    (DISC, (-4.0, 0.4), (0.0, 0.4), True), (DISC, (-4.0, 0.6), (0.0, 0.6), False),
])
def test_path_blocked(row, a, b, expect):
    assert path_blocked(row[0], *row[1:], *a, *b) == expect


def test_any_blocked_with_no_obstacles_blocks_nothing():
    assert not any_blocked(np.zeros((0, 6)), 0.0, 0.0, 5.0, 5.0)
    rows = np.array([BOX, SEG], dtype=float)
    assert any_blocked(rows, 0.0, 0.0, 3.0, 0.0) and not any_blocked(rows, -1.0, -1.0, -1.0, 1.0)


@pytest.mark.parametrize("name", ["closest_point", "obstacle_contact", "clearance", "path_blocked"])
def test_compiled_rule_equals_its_source(name):
    fn = getattr(rules, name)
    py = getattr(fn, "py_func", fn)
    rng = np.random.default_rng(7)
    for row in (BOX, SEG, DISC):
        for _ in range(200):
            pts = list(rng.uniform(-3.0, 5.0, size=4))
            if name == "closest_point":
                args = (row[0], *row[1:5], *pts[:2])
            elif name == "obstacle_contact":
                args = (row[0], *row[1:], R, pts[0], pts[1], pts[0] + 0.02 * pts[2], pts[1] + 0.02 * pts[3])
            elif name == "clearance":
                args = (row[0], *row[1:], *pts[:2])
            else:
                args = (row[0], *row[1:], *pts)
            assert fn(*args) == py(*args)
