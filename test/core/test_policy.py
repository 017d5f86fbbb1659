"""The controller's decisions on crafted observation sequences, for every variant."""
import math

import numpy as np
import pytest

from repatt_ros.core.params import load_params
from repatt_ros.core.policy import (ACQUIRING, AVOIDING, broadcasts, controller_step, HOMING, make_command,
                                    make_controller_state, make_observation, SEARCHING, should_home,
                                    turn_probability)

PB = 0.0025


def core(**kw):
    return load_params(overrides={k.replace("__", "."): v for k, v in kw.items()}).core()


@pytest.mark.parametrize("variant, g_rep, g_att, expect", [
    ("random_walk", 1.0, -1.0, PB),
    ("random_walk", -1.0, 1.0, PB),
    ("repeller", 1.0, 0.0, PB * 10), ("repeller", -1.0, 0.0, PB / 10), ("repeller", 0.0, 5.0, PB),
    ("selective_repulsion", 0.3, -9.0, PB * 10), ("selective_repulsion", -0.3, 9.0, PB / 10),
    ("selective_attraction", 0.0, -0.1, PB * 10), ("selective_attraction", 0.0, 0.1, PB / 10),
    ("selective_attraction", 7.0, 0.0, PB),
    ("rep_att", 1.0, 0.0, PB * 10), ("rep_att", -1.0, 0.0, PB / 10),
    ("rep_att", 1.0, 1.0, PB / 10),    # attraction overrides repulsion (Algorithm 1 literally)
    ("rep_att", -1.0, -1.0, PB * 10),
    ("rep_att", 0.0, 0.0, PB),
    ("global_detector", 1.0, 1.0, PB),
])
def test_turn_probability_algorithm_1(variant, g_rep, g_att, expect):
    assert turn_probability(g_rep, g_att, core(controller__variant=variant)) == pytest.approx(expect)


@pytest.mark.parametrize("g_rep, g_att, expect", [
    (1.0, 1.0, PB), (1.0, -1.0, PB * 100), (-1.0, 1.0, PB / 100), (-1.0, 0.0, PB / 10)])
def test_turn_probability_multiply_option(g_rep, g_att, expect):
    p = core(controller__combine="multiply")
    assert turn_probability(g_rep, g_att, p) == pytest.approx(expect)


@pytest.mark.parametrize("variant, searching, acquiring_many, acquiring_few, homing, avoiding", [
    # (rep, att) broadcast in each situation
    ("random_walk", (0, 0), (0, 0), (0, 0), (0, 0), (0, 0)),
    ("repeller", (1, 0), (1, 0), (1, 0), (1, 0), (1, 0)),
    ("selective_repulsion", (1, 0), (0, 0), (0, 0), (0, 0), (0, 0)),
    ("selective_attraction", (0, 0), (0, 1), (0, 0), (0, 0), (0, 0)),
    ("rep_att", (1, 0), (0, 1), (0, 0), (0, 0), (0, 0)),
    ("global_detector", (0, 0), (0, 0), (0, 0), (0, 0), (0, 0)),
])
def test_who_broadcasts_what(variant, searching, acquiring_many, acquiring_few, homing, avoiding):
    p = core(controller__variant=variant)
    got = [broadcasts(SEARCHING, 0, p), broadcasts(ACQUIRING, 6, p), broadcasts(ACQUIRING, 5, p),
           broadcasts(HOMING, 0, p), broadcasts(AVOIDING, 0, p)]
    assert [tuple(map(int, g)) for g in got] == [searching, acquiring_many, acquiring_few, homing, avoiding]


class OneRobot:
    """One robot (N = 1) fed crafted observations, integrating its own commands kinematically."""

    def __init__(self, p, x=0.0, y=0.0, heading=0.0, seed=0):
        self.p = p
        self.s = make_controller_state(1, p.queue)
        self.o = make_observation(1)
        self.c = make_command(1)
        self.o.x[0], self.o.y[0], self.o.heading[0] = x, y, heading
        self.rng = np.random.default_rng(seed)

    def step(self, rep=0.0, att=0.0, **fields):
        self.o.intensity[0] = (rep, att)
        for k, v in fields.items():
            getattr(self.o, k)[0] = v
        controller_step(self.s, self.o, self.c, self.p, self.rng)
        c = self.c
        self.o.bumped[0] = False
        h = self.o.heading[0] + c.angular[0] * self.p.dt
        self.o.heading[0] = h
        self.o.x[0] += c.linear[0] * self.p.dt * math.cos(h)
        self.o.y[0] += c.linear[0] * self.p.dt * math.sin(h)
        return c

    @property
    def mode(self):
        return int(self.s.mode[0])


def test_rising_and_falling_repulsion_change_the_turn_probability():
    bot = OneRobot(core(controller__p_base=0.0025), x=5.0)
    tps = []
    for rep in (0.5, 0.6, 0.7, 0.65, 0.65):
        tps.append(bot.step(rep=rep).turn_probability[0])
    # Q = 1: no gradient yet, rising, rising, falling, flat
    assert tps == pytest.approx([PB, PB * 10, PB * 10, PB / 10, PB])


def test_attraction_gradient_overrides_repulsion_in_a_sequence():
    bot = OneRobot(core(), x=5.0)
    bot.step(rep=0.5, att=0.2)
    c = bot.step(rep=0.9, att=0.3)          # repulsion rising (x10) but attraction rising (/10)
    assert c.turn_probability[0] == pytest.approx(PB / 10)
    c = bot.step(rep=0.95, att=0.1)         # attraction falling: turn more
    assert c.turn_probability[0] == pytest.approx(PB * 10)


def test_queue_40_block_filter_needs_two_blocks():
    bot = OneRobot(core(signal__queue=40), x=5.0)
    tps = [bot.step(rep=0.01 * k).turn_probability[0] for k in range(81)]
    assert tps[:79] == pytest.approx([PB] * 79)   # gradient 0 until the second block completes
    assert tps[79] == pytest.approx(PB * 10) and tps[80] == pytest.approx(PB * 10)


def test_random_turn_is_a_rotation_in_place_with_no_decision_meanwhile():
    p = core(controller__p_base=1.0)        # always turn
    bot = OneRobot(p, x=5.0, seed=3)
    c = bot.step()
    assert c.linear[0] == 0.0 and abs(c.angular[0]) == pytest.approx(1.57)
    goal = bot.s.goal_heading[0]
    steps = 1
    while bot.s.rotating[0]:
        c = bot.step()
        if bot.s.rotating[0]:
            assert np.isnan(c.turn_probability[0])   # no decision while rotating
            assert c.linear[0] == 0.0
        steps += 1
        assert steps < 200
    # a rotation ends once within heading_tolerance of its goal
    assert abs((bot.o.heading[0] - goal + math.pi) % (2 * math.pi) - math.pi) <= p.heading_tolerance
    # angle ~ N(180, 90) deg, the shorter way: |turn| <= pi takes at most pi / 1.57 s
    assert steps <= math.ceil(math.pi / 1.57 / p.dt) + 2


def test_acquire_pick_up_process_then_search_again():
    p = core()
    bot = OneRobot(p, heading=math.pi / 2)
    c = bot.step(n_seen=1, target_x=1.0, target_y=0.0)     # target 1 m east, robot faces north
    assert bot.mode == ACQUIRING
    assert c.linear[0] == 0.0 and c.angular[0] == pytest.approx(-1.57)  # turns right, in place
    assert c.speaker[0].tolist() == [False, False]
    for _ in range(200):
        c = bot.step(n_seen=1, target_x=1.0, target_y=0.0)
        if c.pickup[0]:
            break
    assert c.pickup[0] and bot.o.x[0] >= 1.0 - p.radius - 1e-9
    done = [bot.step(n_seen=0, processing=True).finish_pickup[0] for _ in range(200)]
    assert done == [False] * 199 + [True]                  # T_p = 5 s = 200 steps, stationary
    assert bot.c.linear[0] == 0.0
    c = bot.step(n_seen=0, processing=False, carried=1)
    assert bot.mode == SEARCHING and c.linear[0] == pytest.approx(p.speed)


def test_acquiring_robot_seeing_many_targets_broadcasts_attraction():
    bot = OneRobot(core())
    c = bot.step(n_seen=6, target_x=2.0, target_y=0.0)
    assert c.speaker[0].tolist() == [False, True]
    c = bot.step(n_seen=5, target_x=2.0, target_y=0.0)
    assert c.speaker[0].tolist() == [False, False]
    assert np.isnan(c.turn_probability[0])               # acquiring robots do not listen


def test_full_load_goes_home_and_deposits():
    p = core()
    bot = OneRobot(p, x=3.0, y=0.0, heading=0.0)
    c = bot.step(carried=5)
    assert bot.mode == HOMING and c.linear[0] == 0.0 and c.angular[0] != 0.0
    for _ in range(400):
        c = bot.step(carried=5)
        if c.deposit[0]:
            break
    assert c.deposit[0]
    assert math.hypot(bot.o.x[0], bot.o.y[0]) <= p.nest_radius + p.radius + 1e-9
    c = bot.step(carried=0)
    assert bot.mode == SEARCHING and c.speaker[0].tolist() == [True, False]


def test_bump_turns_away_then_drives_up_to_one_metre():
    p = core()
    for seed in range(5):
        bot = OneRobot(p, x=10.0, heading=0.0, seed=seed)
        c = bot.step(bumped=True, bump_normal=math.pi)        # wall ahead, outward normal -x
        assert bot.mode == AVOIDING and c.linear[0] == 0.0
        goal = bot.s.goal_heading[0]
        assert abs((goal - math.pi + math.pi) % (2 * math.pi) - math.pi) <= math.pi / 2
        assert c.speaker[0].tolist() == [False, False]       # avoiding robots are silent
        length = bot.s.avoid_length[0]
        assert 0.0 <= length <= 1.0
        driven = 0
        while bot.mode == AVOIDING:
            c = bot.step()
            if bot.mode == AVOIDING:       # the step that ends avoidance drives as searching
                driven += c.linear[0] * p.dt
            assert driven < 1.2
        assert driven == pytest.approx(length, abs=p.speed * p.dt + 1e-9)
        assert bot.mode == SEARCHING


def test_should_home_rules():
    full = core(controller__homing_rule="full")
    empty = core(controller__homing_rule="full_or_empty_view")
    timeout = core(controller__homing_rule="full_or_timeout")
    for p in (full, empty, timeout):
        assert should_home(5, 0.0, False, 0, p)
        assert not should_home(0, 1e9, True, 0, p)
    assert not should_home(2, 1e9, True, 0, full)
    assert should_home(2, 0.0, True, 0, empty) and not should_home(2, 0.0, True, 1, empty)
    assert not should_home(2, 1e9, False, 0, empty)
    assert should_home(2, 60.0, False, 0, timeout) and not should_home(2, 59.9, False, 0, timeout)


def test_timeout_rule_homes_after_60_s_of_fruitless_search():
    p = core()
    bot = OneRobot(p, x=5.0)
    bot.o.carried[0] = 2
    steps = 0
    while bot.mode == SEARCHING:
        bot.step(carried=2)
        steps += 1
        assert steps < 3000
        bot.o.x[0], bot.o.y[0] = 5.0, 0.0   # keep it in open space
    assert bot.mode == HOMING and steps == pytest.approx(60.0 / p.dt, abs=1)


def test_empty_view_rule_homes_right_after_a_pick_up():
    p = core(controller__homing_rule="full_or_empty_view")
    bot = OneRobot(p, x=5.0)
    bot.step(n_seen=1, target_x=5.0, target_y=0.0)   # touching: pick-up request
    for _ in range(200):
        bot.step(processing=True, n_seen=0)
    bot.step(processing=False, carried=1, n_seen=0)
    assert bot.mode == HOMING


def test_one_controller_for_one_or_many_robots():
    """N robots stepped together decide exactly as each stepped alone (same draws)."""
    p = core(controller__p_base=0.2)
    n = 5
    s = make_controller_state(n, p.queue)
    o = make_observation(n)
    c = make_command(n)
    o.x[:] = np.arange(n) * 2.0 + 3.0
    rng = np.random.default_rng(1)
    seq = np.random.default_rng(2).random((30, n, 2))
    together = []
    for t in range(30):
        o.intensity[:] = seq[t]
        controller_step(s, o, c, p, rng)
        together.append(c.angular.copy())
    # the same through N = 1 calls, robot by robot, sharing the generator in robot order
    singles = [OneRobot(p, x=3.0 + 2.0 * i) for i in range(n)]
    rng = np.random.default_rng(1)
    for t in range(30):
        row = []
        for i, bot in enumerate(singles):
            bot.rng = rng
            bot.o.intensity[0] = seq[t, i]
            controller_step(bot.s, bot.o, bot.c, p, rng)
            row.append(bot.c.angular[0])
        assert np.array_equal(np.array(row), together[t])
