"""Parameters: SPEC defaults, typed loading, clear refusals naming the key."""
import math

import pytest
import yaml

from repatt_ros.core.params import (load_params, ParamError, parse_override, SCHEMA, state_colors,
                                    yaml_error_line)
from repatt_ros.core.policy import STATE_NAMES


def test_defaults_are_spec_table_one(defaults):
    c, s, r, w = defaults.controller, defaults.signal, defaults.robot, defaults.world
    assert (c.p_base, c.gain_attract, c.gain_repel, c.capacity) == (0.0025, 10.0, 10.0, 5)
    assert (s.c_max, c.view_range, c.turn_mean_deg, c.turn_std_deg) == (15.0, 3.0, 180.0, 90.0)
    assert (r.speed, c.processing_time, w.robots, w.targets) == (0.605, 5.0, 36, 200)
    assert (s.a0, s.alpha, s.ambient, s.noise_std) == (140.5193, 0.1193, 48.1824, 0.06)
    assert r.radius == 0.177 and r.control_rate == 40.0 and r.turn_rate == 1.57
    # the [choice] defaults of SPEC
    assert (c.combine, c.homing_rule, c.homing_timeout) == ("override", "full_or_timeout", 60.0)
    assert (s.sound_model, s.filter, s.queue) == ("literal", "block", 1)
    assert (w.nest_radius, w.cluster_radius, w.cluster_distance, w.uniform_margin) == (0.5, 3.0, 17.0, 2.0)
    assert defaults.run.time_cap == 5000.0 and defaults.run.idealized_form == "per_trip"


def test_core_view_converts_units(defaults):
    p = defaults.core()
    assert p.dt == 0.025 and p.processing_steps == 200
    assert p.turn_mean == pytest.approx(math.pi) and p.turn_std == pytest.approx(math.pi / 2)
    assert (p.repel, p.attract, p.repeller) == (True, True, False)
    gd = defaults.replace(controller__variant="global_detector").core()
    assert math.isinf(gd.view_range) and not (gd.repel or gd.attract or gd.repeller)


def test_every_schema_key_has_a_default(defaults):
    d = defaults.as_dict()
    assert {s: set(v) for s, v in d.items()} == {s: set(v) for s, v in SCHEMA.items()}


@pytest.mark.parametrize("override, message", [
    ({"signal.queue": 0}, "signal.queue: 0 is out of range"),
    ({"world.robots": -3}, "world.robots: -3 is out of range"),
    ({"controller.p_base": 1.5}, "controller.p_base: 1.5 is out of range"),
    ({"signal.queue": 2.5}, "signal.queue: 2.5 is not an integer"),
    ({"signal.queue": "forty"}, "signal.queue: 'forty' is not a number"),
    ({"signal.filter": "median"}, "signal.filter: 'median' is not allowed; expected one of block, sliding"),
    ({"world.redraw_layout": 1}, "world.redraw_layout: 1 is not allowed; expected true or false"),
    ({"signal.nope": 1}, "signal.nope: unknown key"),
    ({"nope": 1}, "nope: unknown parameter"),
    ({"bogus.queue": 1}, "unknown section 'bogus'"),
    ({"display.color_homing": "green"},
     "display.color_homing: 'green' is not allowed; expected a colour written #rrggbb"),
    ({"display.color_homing": "#12345g"}, "display.color_homing: '#12345g' is not allowed"),
    ({"display.color_homing": "#1234567"}, "display.color_homing: '#1234567' is not allowed"),
])
def test_bad_values_are_refused_naming_the_key(override, message):
    with pytest.raises(ParamError) as err:
        load_params(overrides=override)
    assert message in str(err.value)


def test_range_message_gives_the_allowed_range():
    with pytest.raises(ParamError, match=r"expected int in \[1, 100000\] readings"):
        load_params(overrides={"signal.queue": 0})


def test_bare_keys_and_yaml_values():
    p = load_params(overrides=["queue=40", "controller.homing_rule=full", "turn_rate=.inf"])
    assert p.signal.queue == 40 and p.controller.homing_rule == "full"
    assert math.isinf(p.robot.turn_rate)
    assert parse_override("world.redraw_layout=true") == ("world.redraw_layout", True)
    assert parse_override("display.color_homing=#2ca02c") == ("display.color_homing", "#2ca02c")
    with pytest.raises(ParamError, match="expected key=value"):
        parse_override("queue")


def test_config_file_layer(tmp_path):
    f = tmp_path / "mine.yaml"
    f.write_text("signal:\n  queue: 40\n  comm: noisy_sound\n")
    p = load_params(f, overrides={"signal.queue": 20})
    assert (p.signal.queue, p.signal.comm, p.controller.p_base) == (20, "noisy_sound", 0.0025)


@pytest.mark.parametrize("text, message", [
    ("signal:\n  quuee: 4\n", "signal.quuee: unknown key"),
    ("signals:\n  queue: 4\n", "unknown section 'signals'"),
    ("signal: [1, 2]\n", "section 'signal' must be a mapping"),
    ("- 1\n- 2\n", "expected a mapping of sections"),
    ("signal:\n  queue: [\n", "is not valid YAML"),
])
def test_bad_config_files(tmp_path, text, message):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(ParamError, match=message.replace("[", r"\[")):
        load_params(f)


def test_unreadable_config_file(tmp_path):
    with pytest.raises(ParamError, match="cannot read config file"):
        load_params(tmp_path / "missing.yaml")


def test_tool_sections_defaults(defaults):
    assert defaults.display.color_acquiring == "#1f77b4"
    assert "swarm" not in defaults.as_dict()      # repatt-swarm's run: config/scenarios/paper.yaml


def test_bare_seed_and_time_cap_are_the_runs():
    p = load_params(overrides=["seed=5", "time_cap=100"])
    assert (p.run.seed, p.run.time_cap) == (5, 100.0)
    with pytest.raises(ParamError, match="swarm"):
        load_params(overrides=["swarm.seed=5"])


def test_state_colors_are_rgba_from_the_display_section():
    p = load_params(overrides=["display.color_homing=#ff8000", "display.color_avoiding=#000000"])
    colors = state_colors(p)
    assert tuple(colors) == STATE_NAMES
    assert colors["homing"] == (1.0, 128 / 255, 0.0, 1.0)
    assert colors["avoiding"] == (0.0, 0.0, 0.0, 1.0)
    assert colors["searching"] == (1.0, 1.0, 1.0, 1.0)       # the default white
    assert colors["acquiring"] == (0x1f / 255, 0x77 / 255, 0xb4 / 255, 1.0)


@pytest.mark.parametrize("text, line", [
    ("a: b: c\n", "line 1, column 5: mapping values are not allowed here"),
    ('a: "open\n', "line 2, column 1: found unexpected end of stream "
                   "(while scanning a quoted scalar at line 1, column 4)"),
    ("\tx: 1\n", "line 1, column 1: found character '\\t' that cannot start any token"),
    ("run:\n  seed: 1\n world: 2\n", "line 3, column 2: expected <block end>, but found '<block mapping "
                                     "start>' (while parsing a block mapping at line 1, column 1)"),
])
def test_a_yaml_error_is_one_line_with_its_line_and_column(tmp_path, text, line):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ParamError) as info:
        load_params(path)
    assert str(info.value) == f"config file {path} is not valid YAML: {line}"
    assert yaml_error_line(yaml.YAMLError("plain\nerror")) == "plain error"      # no mark: one line still
