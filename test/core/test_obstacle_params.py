"""world.obstacles (issue 31 item 1): a list of shapes, validated at the edge.

The schema's list-of-items kind (Spec(list, item=...)), each shape's check, the check
against the arena and the nest, one line per bad shape naming its index, its key and
what is allowed, exit status 2 from the command line, and the config hash of the empty
list (the paper's arena) unchanged.
"""
import pytest

from repatt_ros.core.params import load_params, ParamError
from repatt_ros.core.shapes import ALLOWED, check_shape, placement_problems
from repatt_ros.core.spec import Spec

SHAPES = Spec(list, "m", item=check_shape, item_text=ALLOWED)
GOOD = [{"box": [1, 2, 3, 4]}, {"segment": [0, 5, 6, 5], "thickness": 0.2}, {"disc": [-4, -4, 1]}]


def test_good_shapes_come_back_canonical():
    got = SHAPES.check("world.obstacles", GOOD)
    assert got == [{"box": [1.0, 2.0, 3.0, 4.0]}, {"segment": [0.0, 5.0, 6.0, 5.0], "thickness": 0.2},
                   {"disc": [-4.0, -4.0, 1.0]}]
    assert all(isinstance(v, float) for s in got for v in s[next(iter(s))])
    assert SHAPES.check("world.obstacles", []) == [] == SHAPES.check("world.obstacles", None)


@pytest.mark.parametrize("shape, words", [
    ({"box": [3, 0, 1, 2]}, "box: [3, 0, 1, 2] needs x0 < x1 and y0 < y1"),
    ({"box": [0, 0, 1]}, "box: [0, 0, 1] is not 4 finite numbers [x0, y0, x1, y1]"),
    ({"box": [0, 0, 1, float("nan")]}, "is not 4 finite numbers"),
    ({"box": [0, 0, 1, float("inf")]}, "is not 4 finite numbers"),
    ({"box": [0, 0, "a", 1]}, "is not 4 finite numbers"),
    ({"segment": [0, 0, 1, 1]}, "segment: needs thickness"),
    ({"segment": [0, 0, 1, 1], "thickness": 0}, "segment: thickness 0 is not a finite number > 0"),
    ({"segment": [1, 1, 1, 1], "thickness": 0.1}, "needs two distinct ends"),
    ({"disc": [0, 0, -1]}, "disc: radius -1 is not > 0"),
    ({"disc": [0, 0, 1], "thickness": 2}, "disc: unknown key 'thickness'"),
    ({"circle": [0, 0, 1]}, "names no shape (box, segment, disc)"),
    ({"box": [0, 0, 1, 1], "disc": [0, 0, 1]}, "names more than one shape"),
    ([0, 0, 1, 1], "[0, 0, 1, 1] is not a mapping"),
])
def test_a_bad_shape_is_one_line_naming_its_index_key_and_what_is_allowed(shape, words):
    with pytest.raises(ParamError) as err:
        SHAPES.check("world.obstacles", [GOOD[0], shape])
    text = str(err.value)
    assert len(text.splitlines()) == 1
    assert text.startswith("world.obstacles[1] ")
    assert words in text and text.endswith(ALLOWED)


def test_every_bad_shape_has_its_own_line():
    with pytest.raises(ParamError) as err:
        SHAPES.check("world.obstacles", [{"box": [3, 0, 1, 2]}, GOOD[1], {"disc": [0, 0, 0]}])
    lines = str(err.value).splitlines()
    assert [line.split(" ")[0] for line in lines] == ["world.obstacles[0]", "world.obstacles[2]"]


def test_not_a_list_is_refused():
    with pytest.raises(ParamError, match=r"world.obstacles: \{'box'.* is not a list; expected a list of"):
        SHAPES.check("world.obstacles", {"box": [0, 0, 1, 1]})


@pytest.mark.parametrize("shape, words", [
    ({"box": [20, 20, 26, 24]}, "outside the arena (|x| <= 25, |y| <= 25 m)"),
    ({"disc": [24.5, 0, 1]}, "outside the arena"),
    ({"segment": [0, -24.95, 5, -24.95], "thickness": 0.2}, "outside the arena"),
    ({"box": [0.6, -1, 2, 1]}, "comes within 0.6 m of the nest's centre; keep it 0.854 m clear"),
    ({"disc": [1, 0, 0.3]}, "comes within 0.7 m of the nest's centre"),
])
def test_placement_in_the_arena_and_clear_of_the_nest(shape, words):
    lines = placement_problems("world.obstacles", [check_shape(shape)], 25.0, 25.0, 0.5, 0.177)
    assert len(lines) == 1 and lines[0].startswith("world.obstacles[0] ") and words in lines[0]
    assert lines[0].endswith(ALLOWED + (", inside the arena" if "arena" in words else ", clear of the nest"))


def test_touching_a_wall_and_the_margin_is_allowed():
    ok = [{"box": [20, 20, 25, 25]}, {"disc": [0.854 + 1.0, 0, 1.0]}]
    assert placement_problems("world.obstacles", [check_shape(s) for s in ok], 25.0, 25.0, 0.5, 0.177) == []


def test_the_empty_list_and_the_new_choices_at_their_defaults_leave_the_config_hash():
    from repatt_ros.tools.experiments.definitions import config_hash
    base = config_hash(load_params())
    assert load_params().world.obstacles == []
    for same in (["world.obstacles=[]"], ["world.obstacles_block_sight=false"],
                 ["world.obstacles_block_sound=false"], ["controller.homing_avoidance=straight"]):
        assert config_hash(load_params(overrides=same)) == base
    for other in (["world.obstacles=[{box: [1, 2, 3, 4]}]"], ["world.obstacles_block_sight=true"],
                  ["world.obstacles_block_sound=true"], ["controller.homing_avoidance=follow"]):
        assert config_hash(load_params(overrides=other)) != base


def test_a_params_file_round_trip_keeps_the_shapes(tmp_path):
    from repatt_ros.core.run_params import write_params_file
    p = load_params(overrides={"world.obstacles": GOOD})
    q = load_params(write_params_file(p, tmp_path / "p.yaml"))
    assert q == p and q.world.obstacles == SHAPES.check("k", GOOD)


def test_a_bad_shape_from_set_names_it():
    with pytest.raises(ParamError, match=r"^world.obstacles\[0\] disc: radius 0 is not > 0; allowed"):
        load_params(overrides=["world.obstacles=[{disc: [3, 3, 0]}]"])
