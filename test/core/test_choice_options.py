"""The [choice] options of the sensitivity study on crafted cases, worked out by hand.

``signal.noise_kind`` (eq 5's 0.06 as a standard deviation or a bound),
``controller.avoid_turn`` and ``avoid_spread_deg: 0`` (the escape heading after a bump),
``controller.pickup_margin`` (when a target counts as reached) and ``signal.filter_restart``
(the queues restart when a random turn ends).  Every case goes through
``load_params(overrides=...).core()``, so a name selects its branch.
"""
import math

import numpy as np
import pytest

from repatt_ros.core import options
from repatt_ros.core.params import load_params, SCHEMA
from repatt_ros.core.policy import ACQUIRING, AVOIDING, controller_step, make_command, \
    make_controller_state, make_observation, wrap_angle
from repatt_ros.core.signals import sense_intensities
from sim_world.rules import CONTACT_EPS, pickup_reach

PB = 0.0025


def core(*overrides):
    return load_params(overrides=list(overrides)).core()


@pytest.mark.parametrize("key, table", [
    ("controller.avoid_turn", options.AVOID_CODES), ("signal.noise_kind", options.NOISE_CODES),
    ("signal.filter_restart", options.RESTART_CODES), ("signal.filter", options.FILTER_CODES)])
def test_the_schema_allows_exactly_the_coded_names(key, table):
    sec, name = key.split(".")
    assert SCHEMA[sec][name].choices == tuple(table)
    assert sorted(table.values()) == list(range(len(table)))


def test_the_defaults_are_todays_behaviour():
    p = load_params()
    assert (p.controller.avoid_turn, p.signal.noise_kind, p.signal.filter_restart, p.signal.filter,
            p.controller.pickup_margin, p.world.start_mode) == (
        "normal", "std", "search", "block", 0.0, "rings")
    c = p.core()
    assert (c.avoid_turn, c.noise_kind, c.filter_restart, c.pickup_margin) == (
        options.AVOID_NORMAL, options.NOISE_STD, options.RESTART_SEARCH, 0.0)


# --- signal.noise_kind -------------------------------------------------------------------
def _hear_one(p, seed):
    """Repulsion at the origin from one emitter 3 m away (sound, a0 100, alpha 0.1, ambient 40)."""
    out = np.zeros((1, 2))
    sense_intensities(np.zeros(1), np.zeros(1), np.array([3.0]), np.array([0.0]),
                      np.array([[True, False]]), False, p, np.random.default_rng(seed), out)
    return out[0, 0]


SOUND = ["signal.comm=noisy_sound", "signal.a0=100", "signal.alpha=0.1", "signal.ambient=40",
         "signal.noise_std=0.06"]
PURE = 100 * math.exp(-0.3) + 40


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_noise_kind_std_and_bound_by_hand(seed):
    z = np.random.default_rng(seed).standard_normal()
    u = np.random.default_rng(seed).random()
    assert _hear_one(core(*SOUND, "signal.noise_kind=std"), seed) == pytest.approx(PURE * (1 - 0.06 * z))
    assert _hear_one(core(*SOUND, "signal.noise_kind=bound"), seed) == pytest.approx(
        PURE * (1 - 0.06 * (2 * u - 1)))


def test_noise_as_a_bound_stays_within_it_and_is_smaller():
    std = np.array([_hear_one(core(*SOUND), s) for s in range(400)]) / PURE
    bound = np.array([_hear_one(core(*SOUND, "signal.noise_kind=bound"), s) for s in range(400)]) / PURE
    assert np.all(np.abs(bound - 1) <= 0.06 + 1e-12)
    assert np.mean(np.abs(std - 1) > 0.06) > 0.2          # |z| > 1: about 32 % of the draws
    # U(-0.06, 0.06) has sd 0.06 / sqrt(3) = 0.0346 against N's 0.06
    assert np.std(bound) == pytest.approx(0.06 / math.sqrt(3), rel=0.15)
    assert np.std(std) == pytest.approx(0.06, rel=0.15)


# --- one robot, crafted observations -------------------------------------------------------
class Robot:
    """One robot (N = 1) whose observation the test writes field by field."""

    def __init__(self, p, seed=0, **fields):
        self.p = p
        self.s, self.o, self.c = make_controller_state(1, p.queue), make_observation(1), make_command(1)
        self.rng = np.random.default_rng(seed)
        self.put(**fields)

    def put(self, **fields):
        for k, v in fields.items():
            getattr(self.o, k)[0] = v

    def step(self, **fields):
        self.put(**fields)
        controller_step(self.s, self.o, self.c, self.p, self.rng)
        return self.c


# --- controller.avoid_turn and avoid_spread_deg ------------------------------------------
HEADING, NORMAL = 2.0, 0.5      # rad


def _bumped(*overrides, seed=5):
    bot = Robot(core(*overrides), seed=seed, x=3.0, heading=HEADING)
    bot.step(bumped=True, bump_normal=NORMAL)
    return bot


def test_avoidance_by_default_turns_to_the_normal_plus_a_uniform_offset():
    u = np.random.default_rng(5).random(2)
    bot = _bumped()
    assert int(bot.s.mode[0]) == AVOIDING
    assert bot.s.goal_heading[0] == pytest.approx(NORMAL + math.pi / 2 * (2 * u[0] - 1))
    assert bot.s.avoid_length[0] == pytest.approx(1.0 * u[1])


def test_avoidance_spread_zero_turns_to_exactly_the_outward_normal():
    for seed in range(5):
        bot = _bumped("controller.avoid_spread_deg=0", seed=seed)
        assert bot.s.goal_heading[0] == NORMAL
        assert bot.s.avoid_length[0] == pytest.approx(np.random.default_rng(seed).random(2)[1])


def test_avoidance_random_turn_is_heading_plus_n_180_90():
    rng = np.random.default_rng(5)
    z = rng.standard_normal()
    length = rng.random()
    bot = _bumped("controller.avoid_turn=random_turn")
    assert bot.s.goal_heading[0] == pytest.approx(wrap_angle(HEADING + math.pi + math.pi / 2 * z))
    assert bot.s.avoid_length[0] == pytest.approx(length)
    # the normal plays no part: another normal, the same goal
    other = Robot(core("controller.avoid_turn=random_turn"), seed=5, x=3.0, heading=HEADING)
    other.step(bumped=True, bump_normal=-2.5)
    assert other.s.goal_heading[0] == bot.s.goal_heading[0]


# --- controller.pickup_margin --------------------------------------------------------------------
@pytest.mark.parametrize("margin, picks", [(0.0, False), (0.05, False), (0.1, True), (0.2, True)])
def test_pickup_margin_reaches_a_target_0_25_m_away_from_0_073_m(margin, picks):
    """Target 0.25 m ahead: reached when 0.25 <= 0.177 + margin, i.e. margin >= 0.073 m."""
    bot = Robot(core(f"controller.pickup_margin={margin}"), heading=0.0)
    c = bot.step(n_seen=1, target_x=0.25, target_y=0.0)
    assert int(bot.s.mode[0]) == ACQUIRING
    assert bool(c.pickup[0]) is picks
    assert c.linear[0] == (0.0 if picks else 0.605)       # else it drives on towards it


def test_the_worlds_grant_a_pickup_within_the_same_reach():
    assert pickup_reach(0.177) == 0.177 + CONTACT_EPS        # the default: touching the disc
    assert pickup_reach(0.177, 0.0) == pickup_reach(0.177)
    assert pickup_reach(0.177, 0.1) == 0.177 + 0.1 + CONTACT_EPS


# --- signal.filter_restart ------------------------------------------------------------------
@pytest.mark.parametrize("restart, expect", [("search", PB * 10), ("search_and_turn", PB)])
def test_restart_after_a_turn_drops_the_readings_taken_before_it(restart, expect):
    """Restart after a turn: Q = 1, readings 1 then 2 (the turn ends at that step) then 5.

    Without the restart the third step sees a rising repulsion (5 - 2 > 0: P_b G_r);
    with it the queue holds only the reading 5 (no gradient: P_b).
    """
    bot = Robot(core("controller.p_base=0.0025", f"signal.filter_restart={restart}"), x=5.0, heading=1.0)
    c = bot.step(intensity=(1.0, 0.0))
    assert c.turn_probability[0] == pytest.approx(PB)
    bot.s.rotating[0], bot.s.goal_heading[0] = True, 1.0      # a random turn that ends this step
    c = bot.step(intensity=(2.0, 0.0))
    assert math.isnan(c.turn_probability[0]) and c.linear[0] == 0.605 and not bot.s.rotating[0]
    assert bot.s.filt.primed[0, 0] == (restart == "search")   # restarted: no previous block
    c = bot.step(intensity=(5.0, 0.0))
    assert c.turn_probability[0] == pytest.approx(expect)


def test_restart_needs_a_turn_that_ends():
    """A rotation still under way restarts nothing."""
    bot = Robot(core("signal.filter_restart=search_and_turn", "signal.queue=3"), x=5.0, heading=0.0)
    bot.s.rotating[0], bot.s.goal_heading[0] = True, 2.0
    bot.step(intensity=(1.0, 0.0))
    assert bot.s.rotating[0] and bot.s.filt.fill[0, 0] == 1
