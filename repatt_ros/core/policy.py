"""The Rep-Att policy: states, turn probability, broadcasting, homing and avoidance.

One control step of every robot of a swarm (or of the single robot a ROS
controller node drives: N = 1) is :func:`controller_step`.  It reads an
:class:`Observation`, updates the :class:`ControllerState` in place and writes
a :class:`Command`; every array has the robot index first (``[n_robots, ...]``).
No import of rclpy or pybullet: the fast engine, the reference world, the ROS
node and the replay tool call exactly this code.

Frames and units: world frame, metres, radians (headings counter-clockwise
from +x), the nest centred at the origin; speeds in m/s, rates in rad/s; one
control step is ``p.dt`` seconds.

States (SPEC section 2)
=======================
========== =====================================================================
SEARCHING  no target in view: random walk; every step not spent rotating, start
           a turn with probability P_t (Algorithm 1), angle ~ N(mean, std),
           executed as a rotation in place along the shorter way to the new heading
           (at most ``turn_rate``; it ends within ``heading_tolerance`` of the goal).
ACQUIRING  targets in view (within V_r): rotate to the nearest, drive to it,
           request a pick-up when it is within ``radius + pickup_margin`` (it touches
           the disc), stand still T_p for it.
HOMING     rotate to the nest, drive to it, deposit on touching it.  With
           ``controller.homing_avoidance: follow`` a bump while homing is no avoidance:
           the robot follows the obstacle (:func:`_following`, a Bug-style rule on
           bumpers, odometry and the nest bearing) until the nest bearing is free again.
AVOIDING   after a bump: rotate to the obstacle's outward normal plus
           U(-spread, spread) (``controller.avoid_turn: random_turn``: to the heading
           plus N(turn_mean, turn_std), as a random turn), drive straight
           U(0, avoid_distance_max) m, then go to whichever state the situation calls for.
========== =====================================================================

A robot's step
==============
:func:`controller_step` runs each robot's step in these phases, in this order (the order
is part of the interface: a plugin's hooks have their places in it, and the draws are
made in it):

1. **bookkeeping**: the time (s) searching with a partial load and nothing in view
   (``full_or_timeout``);
2. **bump** (:func:`_escape`): a bump while not processing enters AVOIDING (homing with
   ``homing_avoidance: follow``: :func:`_follow_contact`, no draw); draws U(0,1) for the
   escape angle (``avoid_turn: random_turn``: N(0,1)), then U(0,1) for the straight's length;
3. **state**: the function of the robot's state (``_avoiding``, ``_homing``,
   ``_acquiring``, ``_leaves_search``); a state change is entered at once and the step
   goes on in the new state (at most 4 times).  Staying in SEARCHING: the readings
   enter the filter, then the plugin's **search hook**
   (:func:`repatt_ros.core.extension.search_hook`; it may drive the robot instead of
   the random walk), then the random walk (``_searching``): when not rotating, U(0,1)
   for the turn decision, then N(0,1) for the turn angle when a turn starts.  With
   ``filter_restart: search_and_turn`` the filter's queues restart at the step a
   random turn ends;
4. **after**: the plugin's **after hook** (``extension.after_hook``) sees the step's decisions;
5. **broadcast** (:func:`broadcasts`): the speakers of the next step's readings.

World protocol (what the world does with a Command, before the next step)
=========================================================================
* ``pickup[i]``: robot i touches its nearest visible target; the world takes the
  nearest ground target within the robot's radius off the ground (if any is left)
  and sets ``Observation.processing[i]``.
* ``finish_pickup[i]``: T_p is over; the world moves the processed target into the
  robot's load (``carried[i] += 1``) and clears ``processing[i]``.
* ``deposit[i]``: a homing robot touches the nest; the world adds its load to the
  delivered count and sets ``carried[i] = 0``.
* ``speaker[i, k]``: robot i broadcasts signal k during the next step's readings.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from repatt_ros.core.extension import after_hook, ExtState, is_builtin, NO_EXTENSION, search_hook
from repatt_ros.core.gradient_filter import (block_step, filter_reset, filter_update,  # noqa: F401
                                             FilterState, make_filter_state)
from repatt_ros.core.jit import COMPILED_CALLERS_ONLY, HAVE_NUMBA, njit, overload, types
from repatt_ros.core.options import (ACQUIRING, AVOID_NORMAL, AVOIDING, COMBINE_OVERRIDE,  # noqa: F401
                                     FILTER_BLOCK,
                                     HOMING, HOMING_FOLLOW, HOMING_FULL_OR_EMPTY_VIEW, HOMING_FULL_OR_TIMEOUT,
                                     RESTART_TURN, SEARCHING, STATE_NAMES)
from repatt_ros.core.streams import rng_at


class Observation(NamedTuple):
    """What each robot senses at the start of a step (world frame, m, rad)."""

    x: np.ndarray            # float [n], position (odometry), m
    y: np.ndarray            # float [n], m
    heading: np.ndarray      # float [n], rad
    intensity: np.ndarray    # float [n, 2], instantaneous readings, repulsion / attraction
    bumped: np.ndarray       # bool [n], a bump since the last step
    bump_normal: np.ndarray  # float [n], direction (rad) of the obstacle's outward normal
    n_seen: np.ndarray       # int [n], ground targets within V_r (the one processed excluded)
    target_x: np.ndarray     # float [n], nearest visible target (valid when n_seen > 0), m
    target_y: np.ndarray     # float [n], m
    carried: np.ndarray      # int [n], targets in the robot's load
    processing: np.ndarray   # bool [n], a target is being processed (off the ground, not yet carried)


class Command(NamedTuple):
    """What each robot does this step."""

    linear: np.ndarray         # float [n], forward speed, m/s
    angular: np.ndarray        # float [n], rotation rate, rad/s (counter-clockwise)
    speaker: np.ndarray        # bool [n, 2], broadcasting repulsion / attraction
    pickup: np.ndarray         # bool [n], pick-up request
    finish_pickup: np.ndarray  # bool [n], processing done
    deposit: np.ndarray        # bool [n], deposit request
    state: np.ndarray          # int8 [n], SEARCHING / ACQUIRING / HOMING / AVOIDING
    turn_probability: np.ndarray  # float [n], P_t used this step (nan when no decision was taken)


class ControllerState(NamedTuple):
    """The controller's memory, per robot."""

    mode: np.ndarray          # int8 [n]
    rotating: np.ndarray      # bool [n], an in-place rotation to goal_heading is under way
    goal_heading: np.ndarray  # float [n], rad
    avoid_x: np.ndarray       # float [n], where the avoidance straight started, m
    avoid_y: np.ndarray       # float [n], m
    avoid_length: np.ndarray  # float [n], length of the avoidance straight, m
    avoid_driving: np.ndarray  # bool [n], the avoidance turn is done, driving straight
    process_steps: np.ndarray  # int [n], steps spent processing the current target
    just_picked: np.ndarray   # bool [n], a pick-up finished on the previous step
    search_time: np.ndarray   # float [n], s with a partial load and no target in view
    follow_side: np.ndarray   # int8 [n], homing round an obstacle: 0 not, +1 / -1 the way round (ccw / cw)
    follow_hit: np.ndarray    # float [n], m from the nest where the robot met the obstacle
    follow_normal: np.ndarray  # float [n], rad, outward normal of the last contact
    follow_leg: np.ndarray    # int [n], 0: sliding along the obstacle; k >= 1: the k-th probe towards it
    leg_x: np.ndarray         # float [n], m, where the current leg's straight started
    leg_y: np.ndarray         # float [n], m
    filt: FilterState
    ext: ExtState             # a variant's own state and hooks (repatt_ros.core.extension)


def make_observation(n: int) -> Observation:
    """Zeroed observation buffers for ``n`` robots."""
    return Observation(
        x=np.zeros(n), y=np.zeros(n), heading=np.zeros(n), intensity=np.zeros((n, 2)),
        bumped=np.zeros(n, dtype=np.bool_), bump_normal=np.zeros(n),
        n_seen=np.zeros(n, dtype=np.int64), target_x=np.zeros(n), target_y=np.zeros(n),
        carried=np.zeros(n, dtype=np.int64), processing=np.zeros(n, dtype=np.bool_),
    )


def make_command(n: int) -> Command:
    """Zeroed command buffers for ``n`` robots."""
    return Command(
        linear=np.zeros(n), angular=np.zeros(n), speaker=np.zeros((n, 2), dtype=np.bool_),
        pickup=np.zeros(n, dtype=np.bool_), finish_pickup=np.zeros(n, dtype=np.bool_),
        deposit=np.zeros(n, dtype=np.bool_), state=np.zeros(n, dtype=np.int8),
        turn_probability=np.full(n, np.nan),
    )


def make_controller_state(n: int, queue: int, ext: ExtState = NO_EXTENSION) -> ControllerState:
    """Every robot searching, not rotating, with fresh filters of queue size ``queue``.

    ``ext``: a plugin variant's state (:func:`repatt_ros.core.extension.make_ext_state`); a
    built-in variant's is :data:`NO_EXTENSION`.
    """
    return ControllerState(
        mode=np.full(n, SEARCHING, dtype=np.int8), rotating=np.zeros(n, dtype=np.bool_),
        goal_heading=np.zeros(n), avoid_x=np.zeros(n), avoid_y=np.zeros(n),
        avoid_length=np.zeros(n), avoid_driving=np.zeros(n, dtype=np.bool_),
        process_steps=np.zeros(n, dtype=np.int64), just_picked=np.zeros(n, dtype=np.bool_),
        search_time=np.zeros(n), follow_side=np.zeros(n, dtype=np.int8), follow_hit=np.zeros(n),
        follow_normal=np.zeros(n), follow_leg=np.zeros(n, dtype=np.int64), leg_x=np.zeros(n),
        leg_y=np.zeros(n), filt=make_filter_state(n, queue), ext=ext,
    )


@njit(inline="always")
def wrap_angle(a):
    """Angle ``a`` (rad) wrapped to [-pi, pi).

    An angle already in [-pi, pi) comes back unchanged (bit for bit); one within a turn
    of that range is shifted by 2 pi, which is exact (Sterbenz); anything else takes the
    floating-point modulo (a division: about 20 ns, against 1 ns for the shift).
    """
    if a >= -math.pi and a < math.pi:
        return a
    b = a - 2.0 * math.pi if a >= math.pi else a + 2.0 * math.pi
    if b >= -math.pi and b < math.pi:
        return b
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(inline="always")
def turn_probability(grad_rep, grad_att, p):
    """Algorithm 1: the turn probability per step from the two gradients.

    ``P_t = P_b``; with ``repel``, a falling repulsion (dI0 < 0) gives ``P_b / G_r``
    and a rising one ``P_b * G_r``; with ``attract``, a falling attraction gives
    ``P_b * G_a`` and a rising one ``P_b / G_a``.  ``combine = override`` (default):
    a non-zero attraction gradient overrides repulsion (both assign from P_b);
    ``multiply``: the factors compose.
    """
    f_rep = 1.0
    if p.repel:
        if grad_rep < 0.0:
            f_rep = 1.0 / p.gain_repel
        elif grad_rep > 0.0:
            f_rep = p.gain_repel
    f_att = 1.0
    if p.attract:
        if grad_att < 0.0:
            f_att = p.gain_attract
        elif grad_att > 0.0:
            f_att = 1.0 / p.gain_attract
    if p.combine == COMBINE_OVERRIDE:
        if f_att != 1.0:
            return p.p_base * f_att
        return p.p_base * f_rep
    return p.p_base * f_rep * f_att


@njit(inline="always")
def broadcasts(mode, n_seen, p):
    """(repulsion, attraction) broadcast by a robot in ``mode`` seeing ``n_seen`` ground targets.

    Repulsion: every robot in every state for Repeller; otherwise a searching robot
    (no target in view) when ``repel``.  Attraction: an acquiring robot that sees more
    than c_m targets, when ``attract``.  Avoiding robots are silent (but in Repeller).
    """
    rep = p.repeller or (p.repel and mode == SEARCHING and n_seen == 0)
    att = p.attract and mode == ACQUIRING and n_seen > p.capacity
    return rep, att


@njit(inline="always")
def should_home(carried, search_time, just_finished_pickup, n_seen, p):
    """Return the homing rule (SPEC section 5) for a robot not yet homing.

    ``full``: only when the load is c_m.  ``full_or_empty_view``: also right after a
    pick-up when at least one target is carried and none is in view.
    ``full_or_timeout``: also after ``homing_timeout`` s searching with a partial load
    and no target in view.
    """
    if carried >= p.capacity:
        return True
    if carried < 1:
        return False
    if p.homing_rule == HOMING_FULL_OR_EMPTY_VIEW:
        return just_finished_pickup and n_seen == 0
    if p.homing_rule == HOMING_FULL_OR_TIMEOUT:
        return search_time >= p.homing_timeout
    return False


@njit(inline="always")
def rotate_towards(goal, heading, p):
    """Rotation rate (rad/s) that turns ``heading`` to ``goal`` the shorter way, at most ``turn_rate``."""
    err = wrap_angle(goal - heading)
    rate = err / p.dt
    if rate > p.turn_rate:
        return p.turn_rate
    if rate < -p.turn_rate:
        return -p.turn_rate
    return rate


@njit(inline="always")
def _enter(s, filt, i, mode):
    """Switch robot ``i`` to ``mode``; entering searching restarts the filter queues."""
    s.mode[i] = mode
    s.rotating[i] = False
    s.avoid_driving[i] = False
    s.follow_side[i] = 0
    if mode == SEARCHING:
        filter_reset(filt, i)


@njit(inline="always")
def _situation(carried, search_time, n_seen, p):
    """Return the state a robot's situation calls for after avoidance (load, s searching, targets in view)."""
    if should_home(carried, search_time, False, n_seen, p):
        return HOMING
    if n_seen > 0:
        return ACQUIRING
    return SEARCHING


# One function per state: what robot i does in that state this step.  The arguments
# are the robot's values (scalars; no arrays: an array bound to an inlined function
# costs a reference-count pair per call, more than the step).  Each returns
# ``next`` (the state to enter now; the step then goes on in it, at speed 0) or _STAY,
# the speeds (m/s, rad/s) and the new values of what the state changes, which
# ``controller_step`` writes back.  World frame, m, rad.
_STAY = -1
_REP, _ATT = np.int64(0), np.int64(1)   # signal types as int64, not literals: one filter_update compile


@njit(inline="always")
def _avoiding(x, y, heading, carried, n_seen, search_time, rotating, driving, goal, avoid_x,
              avoid_y, avoid_length, p):
    """AVOIDING: rotate to the escape heading ``goal``.

    Drive ``avoid_length`` m straight from where the rotation ended (``avoid_x``, ``avoid_y``), then the
    situation's state.

    Returns ``(next, v, w, rotating, driving, avoid_x, avoid_y)``.
    """
    if rotating:
        if abs(wrap_angle(goal - heading)) > p.heading_tolerance:
            return _STAY, 0.0, rotate_towards(goal, heading, p), rotating, driving, avoid_x, avoid_y
        rotating = False
        driving = True
        avoid_x = x
        avoid_y = y
    dx = x - avoid_x
    dy = y - avoid_y
    if math.sqrt(dx * dx + dy * dy) < avoid_length:
        return _STAY, p.speed, 0.0, rotating, driving, avoid_x, avoid_y
    return _situation(carried, search_time, n_seen, p), 0.0, 0.0, rotating, driving, avoid_x, avoid_y


@njit(inline="always")
def _homing(x, y, heading, carried, p):
    """HOMING: search when empty; rotate to the nest, drive to it, deposit on touching it.

    Returns ``(next, v, w, deposit)``.
    """
    if carried == 0:
        return SEARCHING, 0.0, 0.0, False
    if math.sqrt(x * x + y * y) <= p.nest_radius + p.radius:
        return _STAY, 0.0, 0.0, True
    bearing = math.atan2(-y, -x)
    if abs(wrap_angle(bearing - heading)) > p.heading_tolerance:
        return _STAY, 0.0, rotate_towards(bearing, heading, p), False
    return _STAY, p.speed, 0.0, False


#: homing round an obstacle (``controller.homing_avoidance: follow``, :func:`_following`)
FOLLOW_AWAY = 0.1           # rad, a slide leans this far away from the obstacle (exactly along it, a
#                             rounding error presses into it and every step is a bump)
FOLLOW_TURN = math.pi / 4   # rad, each probe turns this far further towards the obstacle
FOLLOW_LEG = 2.0            # robot radii, the straight of a slide and of a probe
FOLLOW_PROBES = 8           # probes without a contact (a full turn) before the obstacle counts as lost


# a rare path out of the step loop; uncached: its type may name a plugin's state
@njit(cache=False, **COMPILED_CALLERS_ONLY)
def _follow_contact(s, i, x, y, normal, p):
    """Return True when a bump of homing robot ``i`` starts or goes on following the obstacle.

    Only with ``homing_avoidance: follow`` and in HOMING (else False: the bump is avoided as
    in any state).  On a new obstacle the robot remembers its distance from the nest and
    takes the way round whose tangent is nearer the nest bearing (+1: counter-clockwise
    from the outward ``normal``); every contact starts a slide: rotate to the normal plus
    ``side * (pi / 2 - FOLLOW_AWAY)``, drive FOLLOW_LEG radii.  No random draw.
    """
    if p.homing_avoidance != HOMING_FOLLOW or s.mode[i] != HOMING:
        return False
    side = s.follow_side[i]
    if side == 0:
        s.follow_hit[i] = math.sqrt(x * x + y * y)
        side = 1 if wrap_angle(math.atan2(-y, -x) - normal) >= 0.0 else -1
        s.follow_side[i] = side
    s.follow_normal[i] = normal
    s.follow_leg[i] = 0
    s.goal_heading[i] = wrap_angle(normal + side * (0.5 * math.pi - FOLLOW_AWAY))
    s.rotating[i] = True
    return True


# a rare path out of the step loop; uncached: its type may name a plugin's state
@njit(cache=False, **COMPILED_CALLERS_ONLY)
def _following(s, i, x, y, heading, carried, p):
    """HOMING round an obstacle, from bumpers, odometry and the nest bearing: ``(next, v, w, deposit)``.

    Straight homing again (:func:`_homing`, ``follow_side`` 0) once the robot is closer to
    the nest than where it met the obstacle and the nest bearing points away from the last
    contact (``cos(bearing - normal) > 0``), or after FOLLOW_PROBES probes without contact.
    Else the leg under way: rotate to its heading, drive FOLLOW_LEG radii; after a slide
    each probe turns FOLLOW_TURN further towards the obstacle (the side ``follow_side``),
    so the robot keeps touching it and turns round its corners; a bump starts a new slide
    (:func:`_follow_contact`).
    """
    d = math.sqrt(x * x + y * y)
    free = d < s.follow_hit[i] and math.cos(math.atan2(-y, -x) - s.follow_normal[i]) > 0.0
    if carried == 0 or d <= p.nest_radius + p.radius or free or s.follow_leg[i] > FOLLOW_PROBES:
        s.follow_side[i] = 0
        return _homing(x, y, heading, carried, p)
    goal = s.goal_heading[i]
    if s.rotating[i]:
        if abs(wrap_angle(goal - heading)) > p.heading_tolerance:
            return _STAY, 0.0, rotate_towards(goal, heading, p), False
        s.rotating[i] = False
        s.leg_x[i] = x
        s.leg_y[i] = y
    dx = x - s.leg_x[i]
    dy = y - s.leg_y[i]
    if math.sqrt(dx * dx + dy * dy) < FOLLOW_LEG * p.radius:
        return _STAY, p.speed, 0.0, False
    s.follow_leg[i] += 1
    goal = wrap_angle(heading + s.follow_side[i] * FOLLOW_TURN)
    s.goal_heading[i] = goal
    s.rotating[i] = True
    return _STAY, 0.0, rotate_towards(goal, heading, p), False


def follow_contact(s, i, x, y, normal, p):
    """Return :func:`_follow_contact` with ``p.follow_rule`` True; with None, False (compiled, no rule)."""
    return p.follow_rule is not None and _follow_contact(s, i, x, y, normal, p)


def following(s, i, x, y, heading, carried, p):
    """Return :func:`_following` with ``p.follow_rule`` True; with None a constant (follow_side stays 0)."""
    if p.follow_rule is not None:
        return _following(s, i, x, y, heading, carried, p)
    return _STAY, 0.0, 0.0, False


def _without_follow_rule(p) -> bool:
    """Return True when CoreParams type ``p`` has ``follow_rule`` None: its step compiles no follow rule."""
    return isinstance(p.types[p.fields.index("follow_rule")], types.NoneType)


if HAVE_NUMBA:  # pragma: no branch - depends on the install
    @overload(follow_contact, inline="always")
    def _follow_contact_compiled(s, i, x, y, normal, p):
        if _without_follow_rule(p):
            return lambda s, i, x, y, normal, p: False
        return lambda s, i, x, y, normal, p: _follow_contact(s, i, x, y, normal, p)

    @overload(following, inline="always")
    def _following_compiled(s, i, x, y, heading, carried, p):
        if _without_follow_rule(p):
            return lambda s, i, x, y, heading, carried, p: (_STAY, 0.0, 0.0, False)
        return lambda s, i, x, y, heading, carried, p: _following(s, i, x, y, heading, carried, p)


@njit(inline="always")
def _home(s, i, x, y, heading, carried, p):
    """HOMING: :func:`_following` while following an obstacle, else :func:`_homing`."""
    if p.homing_avoidance == HOMING_FOLLOW and s.follow_side[i] != 0:
        return following(s, i, x, y, heading, carried, p)
    return _homing(x, y, heading, carried, p)


@njit(inline="always")
def _acquiring(x, y, heading, carried, n_seen, search_time, processing, target_x, target_y,
               process_steps, just_picked, p):
    """ACQUIRING: stand still while processing (finish after T_p).

    Else home, search, or rotate to the nearest target, drive to it and request a pick-up on touching it.

    Returns ``(next, v, w, process_steps, just_picked, pickup, finish)``.
    """
    if processing:
        process_steps += 1
        if process_steps >= p.processing_steps:
            return _STAY, 0.0, 0.0, 0, True, False, True
        return _STAY, 0.0, 0.0, process_steps, just_picked, False, False
    if should_home(carried, search_time, just_picked, n_seen, p):
        return HOMING, 0.0, 0.0, process_steps, False, False, False
    if n_seen == 0:
        return SEARCHING, 0.0, 0.0, process_steps, False, False, False
    dx = target_x - x
    dy = target_y - y
    if math.sqrt(dx * dx + dy * dy) <= p.radius + p.pickup_margin:
        return _STAY, 0.0, 0.0, 0, False, True, False
    bearing = math.atan2(dy, dx)
    if abs(wrap_angle(bearing - heading)) > p.heading_tolerance:
        return _STAY, 0.0, rotate_towards(bearing, heading, p), process_steps, False, False, False
    return _STAY, p.speed, 0.0, process_steps, False, False, False


@njit(inline="always")
def _leaves_search(carried, n_seen, search_time, p):
    """Leave SEARCHING: ACQUIRING with a target in view and room, HOMING by the homing rule.

    Else _STAY.
    """
    if n_seen > 0 and carried < p.capacity:
        return ACQUIRING
    if should_home(carried, search_time, False, n_seen, p):
        return HOMING
    return _STAY


@njit(inline="always")
def _searching(heading, rotating, goal, grad_rep, grad_att, p, rng):
    """Search (staying in SEARCHING): maybe start a turn, rotate to ``goal`` or drive straight.

    Not rotating, a turn starts with probability P_t (U(0,1) draw, then N(0,1) for the
    angle).  Returns ``(v, w, rotating, goal, P_t, turned)``, P_t nan when no decision
    was taken, ``turned`` True at the step a rotation ends (the robot drives on).
    """
    pt = np.nan
    if not rotating:
        pt = turn_probability(grad_rep, grad_att, p)
        if rng.random() < pt:
            angle = p.turn_mean + p.turn_std * rng.standard_normal()
            goal = wrap_angle(heading + angle)
            rotating = True
    if rotating:
        if abs(wrap_angle(goal - heading)) > p.heading_tolerance:
            return 0.0, rotate_towards(goal, heading, p), rotating, goal, pt, False
        return p.speed, 0.0, False, goal, pt, True
    return p.speed, 0.0, rotating, goal, pt, False


@njit(inline="always")
def _escape(heading, normal, p, r):
    """Phase 2, a bump: the escape heading (rad) and the straight's length (m); draws 2 numbers.

    ``avoid_turn: normal``: the outward ``normal`` plus U(-spread, spread) (one U(0,1));
    ``random_turn``: the heading plus N(turn_mean, turn_std) (one N(0,1)); then U(0,1) for
    the length, ``U(0, avoid_distance_max)``.
    """
    if p.avoid_turn == AVOID_NORMAL:
        goal = normal + p.avoid_spread * (2.0 * r.random() - 1.0)
    else:
        goal = wrap_angle(heading + p.turn_mean + p.turn_std * r.standard_normal())
    return goal, p.avoid_distance_max * r.random()


@njit
def controller_step(s, obs, cmd, p, rng):
    """One control step of every robot, in index order, in the phases of "A robot's step" above.

    ``s``: ControllerState (updated in place); ``obs``: Observation; ``cmd``: Command
    (written); ``p``: CoreParams; ``rng``: numpy Generator, or one per robot
    (:func:`repatt_ros.core.streams.robot_streams`: robot i draws from the i-th).
    All of the controller's draws come from ``rng_at(rng, i)``; a plugin draws from its own
    stream (``s.ext.rng``), so a built-in run's numbers never move.
    """
    # Arrays out of the tuples once: a tuple's attribute per robot costs an atomic refcount pair.
    filt = s.filt
    ext = s.ext
    f_sum, f_fill, f_primed, f_prev, f_grad = (filt.block_sum, filt.fill, filt.primed, filt.prev_mean,
                                               filt.gradient)
    q = filt.ring.shape[2] // 2
    s_mode, s_rotating, s_goal = s.mode, s.rotating, s.goal_heading
    s_avoid_x, s_avoid_y, s_avoid_length = s.avoid_x, s.avoid_y, s.avoid_length
    s_avoid_driving, s_process, s_just, s_search = (s.avoid_driving, s.process_steps,
                                                    s.just_picked, s.search_time)
    o_x, o_y, o_heading, o_intensity = obs.x, obs.y, obs.heading, obs.intensity
    o_bumped, o_normal, o_seen = obs.bumped, obs.bump_normal, obs.n_seen
    o_tx, o_ty, o_carried, o_processing = obs.target_x, obs.target_y, obs.carried, obs.processing
    c_linear, c_angular, c_speaker = cmd.linear, cmd.angular, cmd.speaker
    c_pickup, c_finish, c_deposit = cmd.pickup, cmd.finish_pickup, cmd.deposit
    c_state, c_pt = cmd.state, cmd.turn_probability
    for i in range(o_x.shape[0]):
        x = o_x[i]
        y = o_y[i]
        heading = o_heading[i]
        carried = o_carried[i]
        n_seen = o_seen[i]
        c_pickup[i] = False
        c_finish[i] = False
        c_deposit[i] = False
        c_pt[i] = np.nan
        r = rng_at(rng, i)
        # 1. bookkeeping: s with a partial load and nothing in view (full_or_timeout)
        if carried >= 1 and n_seen == 0 and (s_mode[i] == SEARCHING or s_mode[i] == AVOIDING):
            s_search[i] += p.dt
        elif n_seen > 0 or carried == 0:
            s_search[i] = 0.0
        # 2. bump
        if o_bumped[i] and not o_processing[i] and not follow_contact(s, i, x, y, o_normal[i], p):
            _enter(s, filt, i, AVOIDING)
            s_goal[i], s_avoid_length[i] = _escape(heading, o_normal[i], p, r)
            s_rotating[i] = True
        # 3. state
        v = 0.0
        w = 0.0
        for _ in range(4):  # a state change is entered at once and the step goes on in it
            mode = s_mode[i]
            if mode == AVOIDING:
                nxt, v, w, rot, drv, ax, ay = _avoiding(
                    x, y, heading, carried, n_seen, s_search[i], s_rotating[i], s_avoid_driving[i],
                    s_goal[i], s_avoid_x[i], s_avoid_y[i], s_avoid_length[i], p)
                s_rotating[i] = rot
                s_avoid_driving[i] = drv
                s_avoid_x[i] = ax
                s_avoid_y[i] = ay
            elif mode == HOMING:
                nxt, v, w, dep = _home(s, i, x, y, heading, carried, p)
                if dep:
                    c_deposit[i] = True
            elif mode == ACQUIRING:
                nxt, v, w, steps, just, pick, fin = _acquiring(
                    x, y, heading, carried, n_seen, s_search[i], o_processing[i], o_tx[i], o_ty[i],
                    s_process[i], s_just[i], p)
                s_process[i] = steps
                s_just[i] = just
                if pick:
                    c_pickup[i] = True
                if fin:
                    c_finish[i] = True
            else:
                nxt = _leaves_search(carried, n_seen, s_search[i], p)
                if nxt == _STAY:  # the readings enter the filter only while searching
                    g_rep = 0.0   # the readings enter the filter (inline: bench/instructions.py)
                    g_att = 0.0
                    if p.filter_mode == FILTER_BLOCK and (p.repel or p.attract):
                        (f_sum[i, 0], f_fill[i, 0], f_primed[i, 0], f_prev[i, 0], f_grad[i, 0]) = block_step(
                            f_sum[i, 0], f_fill[i, 0], f_primed[i, 0], f_prev[i, 0], f_grad[i, 0],
                            o_intensity[i, 0], q)
                        (f_sum[i, 1], f_fill[i, 1], f_primed[i, 1], f_prev[i, 1], f_grad[i, 1]) = block_step(
                            f_sum[i, 1], f_fill[i, 1], f_primed[i, 1], f_prev[i, 1], f_grad[i, 1],
                            o_intensity[i, 1], q)
                        g_rep = f_grad[i, 0]
                        g_att = f_grad[i, 1]
                    elif p.repel or p.attract:   # Random Walk and the Global Detector use no gradient
                        g_rep = filter_update(filt, i, _REP, o_intensity[i, 0], p.filter_mode)
                        g_att = filter_update(filt, i, _ATT, o_intensity[i, 1], p.filter_mode)
                    handled, v, w, rot, goal = search_hook(ext, i, x, y, heading, s_rotating[i], s_goal[i], p)
                    if not handled:
                        v, w, rot, goal, pt, turned = _searching(heading, rot, goal, g_rep, g_att, p, r)
                        c_pt[i] = pt
                        if turned and p.filter_restart == RESTART_TURN:
                            filter_reset(filt, i)
                    s_rotating[i] = rot
                    s_goal[i] = goal
            if nxt == _STAY:
                break
            _enter(s, filt, i, nxt)

        c_linear[i] = v
        c_angular[i] = w
        c_state[i] = s_mode[i]
        # 4. after
        after_hook(ext, i, x, y, heading, s_mode[i], carried, n_seen, c_pickup[i], c_finish[i],
                   c_deposit[i], p)
        # 5. broadcast
        rep, att = broadcasts(s_mode[i], n_seen, p)
        c_speaker[i, 0] = rep
        c_speaker[i, 1] = att


#: controller_step compiled apart, uncached, for plugin variants (see :func:`step_function`)
_controller_step_uncached = njit(cache=False)(getattr(controller_step, "py_func", controller_step)) \
    if HAVE_NUMBA else controller_step


def step_function(ext: ExtState):
    """Return the compiled :func:`controller_step` for a state whose ``ext`` is ``ext``.

    A built-in run (:data:`NO_EXTENSION`) gets the cached kernel; a plugin variant's run a
    copy compiled in this process and never written to the kernel cache: the cache's
    index is one file per kernel, and a signature naming a plugin's classes, read back by
    a process without that plugin, would break it for every run.
    """
    return controller_step if is_builtin(ext) else _controller_step_uncached
