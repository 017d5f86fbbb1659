"""One robot's Rep-Att controller fed with decoded sensor messages (no rclpy, no pybullet).

:class:`RobotController` is what ``controller_node`` and ``repatt-replay check``
both run: it keeps the latest reading of each sensor topic (as plain numbers),
and :meth:`RobotController.step` turns one odometry pose into one control step of
:func:`repatt_ros.core.policy.controller_step` with N = 1, the very function the fast
engine runs, returning a :class:`Decision`.

Frames and units: poses in the ``odom`` frame (m, rad); the core works relative to
the nest at (``nest_x``, ``nest_y``) in odom; targets arrive in ``base_link``
(x forward, y left, m) and the nearest one is handed to the core in odom.
The random draws come from ``numpy.random.default_rng([seed, robot_id])``.

Optional ``virtual_walls`` (a :class:`repatt_ros.core.virtual_walls.VirtualWalls` in odom,
SPEC experiment 5): when no bumper was pressed, a robot that drove forward in the
last step (its last command had linear > 0) and now touches a virtual wall while
heading into it gets a bump with the wall's normal (pointing back into the arena),
as a real wall would press a bumper.  Rotating in place presses nothing, so the
avoidance turn away from the wall is not interrupted.  Without walls (the default)
nothing changes.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from repatt_ros.core import compile_notice, frames
from repatt_ros.core.extension import ExtState
from repatt_ros.core.plugins import compile_errors_named
from repatt_ros.core.policy import (make_command, make_controller_state, make_observation, STATE_NAMES,
                                    step_function)
from repatt_ros.core.streams import robot_streams
from repatt_ros.core.variants import ext_state_for

#: what the compile notice says the controller's first step costs when it compiles
ABOUT = "10 s here, more on a loaded machine"


class Decision(NamedTuple):
    """The outputs of one control step, as the node publishes them."""

    linear: float                 # m/s, cmd_vel linear.x
    angular: float                # rad/s, cmd_vel angular.z
    speaker: tuple[int, int]      # (repulsion on, attraction on)
    state: str                    # searching | acquiring | homing | avoiding
    requests: tuple[int, int, int]   # (pickup, finish_pickup, deposit)


class RobotController:
    """The core policy for one robot, stepped once per odometry pose.

    ``params`` is a :class:`repatt_ros.core.params.Params`.  Sensor setters keep the
    latest value; a pressed bumper is remembered until the next step consumes it.
    """

    def __init__(self, params, seed: int = 0, robot_id: int = 0,
                 nest_x: float = 0.0, nest_y: float = 0.0, virtual_walls=None):
        self.params = params
        self.virtual_walls = virtual_walls
        self.seed, self.robot_id = int(seed), int(robot_id)
        self.nest_x, self.nest_y = float(nest_x), float(nest_y)
        self.reset()

    def reset(self) -> None:
        """Fresh state and random stream (as at start-up)."""
        self.core = self.params.core()
        self.state = make_controller_state(1, self.core.queue,
                                           ext_state_for(self.params, 1, [self.seed, self.robot_id]))
        self.controller_step = step_function(self.state.ext)
        self.obs = make_observation(1)
        self.cmd = make_command(1)
        self.rng = np.random.default_rng([self.seed, self.robot_id])
        self.rep = self.att = 0.0
        self.bumper: int | None = None
        self.targets: list[tuple[float, float]] = []
        self.carried = 0
        self.processing = False
        self.steps = 0
        self.wall_bumps = 0

    # --- inputs ------------------------------------------------------------
    def set_mic(self, repulsion: float | None = None, attraction: float | None = None) -> None:
        """Instantaneous intensities (linear units) of the two signal types."""
        if repulsion is not None:
            self.rep = float(repulsion)
        if attraction is not None:
            self.att = float(attraction)

    def bumper_event(self, bumper: int, state: int) -> None:
        """Take a Kobuki BumperEvent: ``bumper`` LEFT=0 CENTER=1 RIGHT=2, ``state`` PRESSED=1."""
        if state == frames.PRESSED:
            if bumper not in frames.BUMPER_BEARING:
                raise ValueError(f"bumper: {bumper} is not LEFT=0, CENTER=1 or RIGHT=2")
            self.bumper = int(bumper)

    def set_targets(self, targets) -> None:
        """Visible targets, an iterable of (x, y) in base_link (m)."""
        self.targets = [(float(x), float(y)) for x, y in targets]

    def set_carried(self, carried: int) -> None:
        self.carried = int(carried)

    def set_processing(self, processing: bool) -> None:
        self.processing = bool(processing)

    # --- one control step --------------------------------------------------
    def step(self, x: float, y: float, heading: float) -> Decision:
        """One control step at the odom pose (x, y in m, heading in rad)."""
        self.prepare(x, y, heading)
        if self.steps == 0:   # the first step compiles (a plugin's hooks: errors name its file)
            args = (self.state, self.obs, self.cmd, self.core, self.rng)
            compile_notice.announce_call(self.controller_step, args, "the controller's kernels", ABOUT)
            with compile_errors_named(self.state.ext):
                self.controller_step(*args)
        else:
            self.controller_step(self.state, self.obs, self.cmd, self.core, self.rng)
        return self.finish()

    def prepare(self, x: float, y: float, heading: float) -> None:
        """Write the observation of a step at the odom pose (x, y m, heading rad), consuming the bumper.

        The first half of :meth:`step`; the core's step and :meth:`finish` follow (for N
        controllers at once: :class:`ControllerBatch`).
        """
        wall = None
        if self.virtual_walls is not None and self.bumper is None and self.cmd.linear[0] > 0.0:
            wall = self.virtual_walls.bump(x, y, heading)   # walls live in odom, not nest-relative
        x, y = x - self.nest_x, y - self.nest_y
        o = self.obs
        o.x[0], o.y[0], o.heading[0] = x, y, heading
        o.intensity[0, 0], o.intensity[0, 1] = self.rep, self.att
        bumper, self.bumper = self.bumper, None
        o.bumped[0] = bumper is not None or wall is not None
        if bumper is not None:
            o.bump_normal[0] = frames.bump_normal(bumper, heading)
        else:
            o.bump_normal[0] = wall if wall is not None else 0.0
            self.wall_bumps += wall is not None
        o.n_seen[0] = len(self.targets)
        if self.targets:
            bx, by = min(self.targets, key=lambda t: t[0] * t[0] + t[1] * t[1])
            o.target_x[0], o.target_y[0] = frames.to_odom(x, y, heading, bx, by)
        o.carried[0] = self.carried
        o.processing[0] = self.processing

    def finish(self) -> Decision:
        """Count the step the core just ran and return its :class:`Decision`."""
        self.steps += 1
        return self.decision()

    def decision(self) -> Decision:
        """Return the outputs of the last step."""
        c = self.cmd
        return Decision(float(c.linear[0]), float(c.angular[0]),
                        (int(c.speaker[0, 0]), int(c.speaker[0, 1])), STATE_NAMES[int(c.state[0])],
                        (int(c.pickup[0]), int(c.finish_pickup[0]), int(c.deposit[0])))


def _rows(arrays, i: int):
    """Return the same (nested) NamedTuple of arrays with every array cut to row ``i`` (views).

    A plugin's :class:`ExtState`: its memory cut to row ``i``, its options as they are,
    robot ``i``'s own stream.
    """
    if isinstance(arrays, np.ndarray):
        return arrays[i:i + 1]
    if isinstance(arrays, ExtState):
        rng = arrays.rng[i] if hasattr(arrays.rng, "__getitem__") else arrays.rng
        return ExtState(_rows(arrays.memory, i), arrays.options, rng)
    return type(arrays)(*(_rows(a, i) for a in arrays))


def _stack(parts):
    """Return one (nested) NamedTuple of arrays from N of one row each (copies, rows in order).

    :class:`ExtState` parts: memories stacked, the first's options (the controllers share
    one core), the robots' own streams as one :func:`robot_streams` list (none: 0).
    """
    first = parts[0]
    if isinstance(first, np.ndarray):
        return np.ascontiguousarray(np.concatenate(parts))
    if isinstance(first, ExtState):
        rng = robot_streams([p.rng for p in parts]) if not isinstance(first.rng, int) else 0
        return ExtState(_stack([p.memory for p in parts]), first.options, rng)
    return type(first)(*(_stack([p[k] for p in parts]) for k in range(len(first))))


class ControllerBatch:
    """N :class:`RobotController` stepped by one call of the core (arrays of N robots).

    ``controllers``: controllers of one core (equal ``core`` parameters, ValueError
    otherwise).  Their states, observations and commands move into arrays of N rows
    (row k = ``controllers[k]``), and each controller keeps views of its row, so its
    setters, :meth:`RobotController.prepare`, :meth:`RobotController.finish` and
    :meth:`RobotController.decision` work unchanged; robot k draws from its own
    generator (:func:`repatt_ros.core.streams.robot_streams`).  :meth:`step` gives, bit
    for bit, what N calls of :meth:`RobotController.step` give, for the cost of about
    one.  A controller that is :meth:`RobotController.reset` leaves the batch (it has
    arrays of its own again): see :meth:`holds`.
    """

    def __init__(self, controllers):
        self.controllers = list(controllers)
        if not self.controllers:
            raise ValueError("ControllerBatch: no controller given")
        core = self.controllers[0].core
        for c in self.controllers[1:]:
            if c.core != core or type(c.state.ext.memory) is not type(self.controllers[0].state.ext.memory):
                raise ValueError(f"ControllerBatch: robot {c.robot_id}'s core parameters differ "
                                 f"from robot {self.controllers[0].robot_id}'s")
        self.core = core
        self.state = _stack([c.state for c in self.controllers])
        self.obs = _stack([c.obs for c in self.controllers])
        self.cmd = _stack([c.cmd for c in self.controllers])
        self.rngs = robot_streams(c.rng for c in self.controllers)
        self.controller_step = step_function(self.state.ext)
        self.stepped = False
        for k, c in enumerate(self.controllers):
            c.state, c.obs, c.cmd = _rows(self.state, k), _rows(self.obs, k), _rows(self.cmd, k)

    def holds(self, controller) -> bool:
        """Return True while ``controller`` works on its row of this batch (not reset since)."""
        return controller.state.mode.base is self.state.mode and \
            any(c is controller for c in self.controllers)

    def step(self) -> list[Decision | None]:
        """Run the core's step of every controller (each :meth:`RobotController.prepare`-d); their decisions.

        None for a controller no longer held (:meth:`holds`): its row was stepped, not it.
        """
        args = (self.state, self.obs, self.cmd, self.core, self.rngs)
        if not self.stepped:
            compile_notice.announce_call(self.controller_step, args, "the composed controllers' kernels",
                                         ABOUT)
            self.stepped = True
        with compile_errors_named(self.state.ext):
            self.controller_step(*args)
        mode = self.state.mode
        return [c.finish() if c.state.mode.base is mode else None for c in self.controllers]
