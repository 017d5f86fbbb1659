"""Each option name selects its behaviour: name -> params.core() code -> the kernel's branch.

Every case goes through ``load_params(overrides=...).core()``, so reordering a code
table of :mod:`repatt_ros.core.options` (or a kernel comparing against another
number) makes a name run another rule and fails here.  Expected values are worked
out by hand from SPEC's equations.
"""
import math

import numpy as np
import pytest

from repatt_ros.core import options
from repatt_ros.core.gradient_filter import filter_update, make_filter_state
from repatt_ros.core.params import load_params, SCHEMA
from repatt_ros.core.policy import should_home, turn_probability
from repatt_ros.core.signals import sense_intensities

PB = 0.0025


def core(*overrides):
    return load_params(overrides=list(overrides)).core()


@pytest.mark.parametrize("key, table", [
    ("controller.combine", options.COMBINE_CODES), ("controller.homing_rule", options.HOMING_CODES),
    ("signal.filter", options.FILTER_CODES), ("signal.sound_model", options.SOUND_MODEL_CODES)])
def test_the_schema_allows_exactly_the_coded_names(key, table):
    sec, name = key.split(".")
    assert SCHEMA[sec][name].choices == tuple(table)
    assert sorted(table.values()) == list(range(len(table)))      # distinct codes


def test_state_names_follow_the_state_codes():
    assert options.STATE_NAMES[options.SEARCHING] == "searching"
    assert options.STATE_NAMES[options.ACQUIRING] == "acquiring"
    assert options.STATE_NAMES[options.HOMING] == "homing"
    assert options.STATE_NAMES[options.AVOIDING] == "avoiding"


# controller.combine, with G_r = 4 and G_a = 10 so that every product is told apart:
# a rising repulsion (factor G_r) and a falling attraction (factor G_a).
@pytest.mark.parametrize("combine, g_rep, g_att, expect", [
    ("override", 1.0, -1.0, PB * 10),         # attraction overrides: P_b * G_a
    ("multiply", 1.0, -1.0, PB * 4 * 10),     # P_b * G_r * G_a
    ("override", -1.0, 1.0, PB / 10),         # P_b / G_a
    ("multiply", -1.0, 1.0, PB / 4 / 10),     # P_b / G_r / G_a
    ("override", 1.0, 0.0, PB * 4),           # no attraction gradient: repulsion alone
    ("multiply", 1.0, 0.0, PB * 4),
])
def test_combine_names_select_their_rule(combine, g_rep, g_att, expect):
    p = core("controller.variant=rep_att", "controller.gain_repel=4", "controller.gain_attract=10",
             f"controller.combine={combine}")
    assert turn_probability(g_rep, g_att, p) == pytest.approx(expect, rel=1e-12)


# should_home(carried, search_time s, just_finished_pickup, n_seen), capacity 5, timeout 60 s
CASES = {
    "full load": (5, 0.0, False, 3),
    "partial, pick-up just done, nothing in view": (2, 0.0, True, 0),
    "partial, pick-up just done, targets in view": (2, 0.0, True, 1),
    "partial, searched 61 s with nothing in view": (2, 61.0, False, 0),
    "partial, searched 59 s": (2, 59.0, False, 0),
    "empty, searched 61 s": (0, 61.0, True, 0),
}
DECISIONS = {   # rule -> expected decision per case, in the order of CASES
    "full": [True, False, False, False, False, False],
    "full_or_empty_view": [True, True, False, False, False, False],
    "full_or_timeout": [True, False, False, True, False, False],
}


@pytest.mark.parametrize("rule", list(DECISIONS))
def test_homing_rule_names_select_their_rule(rule):
    p = core(f"controller.homing_rule={rule}", "controller.capacity=5", "controller.homing_timeout=60")
    got = [bool(should_home(c, t, j, n, p)) for c, t, j, n in CASES.values()]
    assert got == DECISIONS[rule]


READINGS = [1.0, 2.0, 4.0, 8.0, 16.0, 32.0]


@pytest.mark.parametrize("name, expect", [
    # Q = 2, blocks [1, 2] -> 1.5, [4, 8] -> 6, [16, 32] -> 24: gradients 4.5 and 18, held
    ("block", [0.0, 0.0, 0.0, 4.5, 4.5, 18.0]),
    # Q = 2, (x[t] - x[t-2]) / 2 once 3 readings are in: (4-1)/2, (8-2)/2, (16-4)/2, (32-8)/2
    ("sliding", [0.0, 0.0, 1.5, 3.0, 6.0, 12.0]),
])
def test_filter_names_select_their_queues(name, expect):
    p = core(f"signal.filter={name}", "signal.queue=2")
    f = make_filter_state(1, p.queue)
    got = [filter_update(f, 0, 1, r, p.filter_mode) for r in READINGS]
    assert got == pytest.approx(expect, abs=1e-12)


def _hear(p, on):
    """Intensities (repulsion, attraction) at the origin from emitters 3 m and 20 m away."""
    out = np.zeros((1, 2))
    ex, ey = np.array([3.0, 0.0]), np.array([0.0, 20.0])
    sense_intensities(np.zeros(1), np.zeros(1), ex, ey, np.array(on, dtype=np.bool_), False, p,
                      np.random.default_rng(0), out)
    return out[0]


SOUND = ["signal.comm=sound", "signal.c_max=15", "signal.a0=100", "signal.alpha=0.1",
         "signal.ambient=40"]


@pytest.mark.parametrize("name, expect_rep, expect_att", [
    # literal: each source within c_max adds a0 exp(-alpha d) + ambient; the 20 m one adds 0;
    # with no source on, 0.  Repulsion: both emitters on; attraction: none on.
    ("literal", 100 * math.exp(-0.3) + 40, 0.0),
    # physical: ambient once plus every source, no cut-off
    ("physical", 40 + 100 * math.exp(-0.3) + 100 * math.exp(-2.0), 40.0),
])
def test_sound_model_names_select_their_sums(name, expect_rep, expect_att):
    got = _hear(core(*SOUND, f"signal.sound_model={name}"), [[True, False], [True, False]])
    assert got == pytest.approx([expect_rep, expect_att], rel=1e-12)


def test_comm_names_select_the_amplitude_model():
    # ideal: eq 1, (c_max - d) / c_max = (15 - 3) / 15 for the near source, 0 for the far one
    ideal = _hear(core("signal.comm=ideal", "signal.c_max=15"), [[True, False], [True, False]])
    assert ideal == pytest.approx([0.8, 0.0], rel=1e-12)
    sound = _hear(core(*SOUND), [[True, False], [True, False]])
    assert sound == pytest.approx([100 * math.exp(-0.3) + 40, 0.0], rel=1e-12)
