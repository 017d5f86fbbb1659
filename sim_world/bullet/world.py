"""The pybullet physics world that the ROS world node (:mod:`repatt_ros.ros.world_node`) steps.

No ROS import here.

Two classes, as in pybullet's own robot examples, kept apart:

* :class:`BulletRobot` (:mod:`sim_world.bullet.robot`) -- one Turtlebot2 / Kobuki body
  (``sim_world/bullet/urdf/turtlebot2.urdf``) in a given
  :class:`pybullet_utils.bullet_client.BulletClient`: differential-drive commands, pose,
  and the three front bumpers.
* :class:`BulletWorld` -- its own physics client (``pybullet.DIRECT``; the global
  ``pybullet`` module is never used for simulation, so several worlds live side by
  side in one process), the arena of :func:`sim_world.scenario.build_scenario`,
  target bookkeeping, requests, and the observations a world node publishes.

Frames and units
================
World frame: x right, y up, z up out of the ground, metres, the nest centred at the
origin (as :mod:`sim_world.scenario`); headings (yaw) in radians counter-clockwise
from +x.  Robot frame ``base_link`` (REP-103/105): x forward, y left; a bearing is
counter-clockwise from forward (left positive, as
:data:`repatt_ros.core.frames.BUMPER_BEARING`).  Speeds m/s, rates rad/s, time s.

The world (what is a body, what is bookkeeping)
===============================================
============== ================================================================
ground         static plane (``GEOM_PLANE``, nothing downloaded), friction 1
walls          four static boxes whose inner faces are the arena's edges
               ``x = +-half_x``, ``y = +-half_y``, ``WALL_HEIGHT`` high
nest           a static cylinder centred at the origin: an obstacle for every
               robot.  A homing robot that touches it deposits: that contact is
               allowed, so it is *not* reported as a bump for a robot whose last
               command's ``state`` was HOMING (the fast engine's "the nest, unless
               homing").  Its collision radius is ``nest_radius + p.radius -
               body_radius - NEST_CONTACT_INSET``, so a robot resting against it has
               its centre at ``nest_radius + p.radius - NEST_CONTACT_INSET``: within
               the controller's touching distance ``nest_radius + p.radius`` (the
               URDF body is 0.178 m, the controller's disc ``robot.radius``).
obstacles      ``world.obstacles`` and the static-source disc of the scenario, static
               bodies of their shapes (:meth:`BulletWorld._make_obstacle`): a bump on
               one is a bumper press as on any body, its side from the contact's bearing
robots         :class:`BulletRobot` bodies; they collide with everything above
               and with each other
targets        points, not bodies: positions ``float [m, 2]``, on-ground flags
============== ================================================================

Step (:meth:`BulletWorld.step`, one control period ``p.dt`` = 1/40 s), in the fast
engine's order (:mod:`sim_world.engine.kernels`), after the controller has seen
:meth:`BulletWorld.observe`:

1. requests, robot by robot, by the rules of :mod:`sim_world.rules`: ``pickup`` (not
   while processing) takes the nearest ground target within ``p.radius + p.pickup_margin +
   CONTACT_EPS`` of the robot centre off the ground (ties to the lower index) and sets
   ``processing``; ``finish_pickup`` moves the processed target into the load
   (``carried += 1``); ``deposit`` with a load and the robot disc touching the nest
   (centre within ``nest_radius + p.radius + DEPOSIT_SLACK`` of the origin) delivers
   the load;
2. speakers: ``speaker[i, k]`` is what robot i broadcasts during the next readings;
3. move: every robot gets ``apply_cmd(linear, angular)`` and the physics advances
   ``substeps`` steps of ``p.dt / substeps`` s (1/120 s at 40 Hz); the bumpers that
   went down after any sub-step (pressed now, released the sub-step before) are the
   next observation's bump events.  As on a Kobuki (BumperEvent on each transition),
   a bumper held down against an obstacle is one event, not one per step: the policy
   starts one avoidance per contact, as in the fast engine, where only a refused move
   is a bump (reporting the held bumper every step restarted the avoidance, and its
   rotation, every 25 ms while touching: 8 robots were in contact ~4 steps a second).
   For the same reason a bumper counts as down only while the robot's command drives
   it (``linear != 0``) and only for a contact it drives into (bearing within +-90
   degrees; the side bumpers reach to 100): rotating in place against a wall, standing
   while another robot pushes it, or driving off along a wall is no bump, as none is a
   refused move in the engine; a bumper still in contact when the robot drives on into
   the obstacle goes down then.
   (Counting those presses re-started about half of all avoidances: in 6 runs of the
   agreement scenario 335 of 660 presses came while an avoiding robot rotated in place,
   and avoiding took 15.5 % of the robots' time against the engine's 13.7 %.)

Randomness: one ``numpy.random.Generator`` seeded with the world's seed draws the
scenario's start headings first, then the microphone noise (one draw per reading
with a source in range in the noisy sound model, in
:func:`repatt_ros.core.signals.sense_intensities`' order).
pybullet DIRECT is deterministic for identical call sequences, so the same params,
seed and commands give bit-identical poses.

Differences from the kinematic engine
=====================================
* Speeds are reached through the wheel motors (``MAX_WHEEL_TORQUE``) behind a
  velocity smoother (``bullet.accel_limit``, 3 m/s^2 by default, as the Kobuki's
  velocity smoother sits in front of its motors): 0 to 0.605 m/s takes about 0.2 s,
  so 2 s of straight driving from rest covers about 1.15 m, not 1.21 m; a 1 s
  rotation at 1.57 rad/s turns about 1.54 rad.  Rotation rates are not smoothed.
* Obstacles are solid: a robot pushing against one stays in contact (its bumper stays
  pressed) and may slide along it, instead of a refused move.
* The policy's rotations are dead-beat (rate = heading error / dt, then drive once
  within ``heading_tolerance``).  A rotation stops within one control step when the
  wheels only have to brake it; without the smoother, the step from a rotation to
  full speed asks for ~24 m/s^2, the tyres' friction (~9.8 m/s^2) goes into the
  forward slip, the yaw runs on ~0.04 rad, and with the default 0.01 rad tolerance
  the robot chattered between rotating and driving (4 robots delivered nothing in
  150 s; with the smoother they deliver as in the fast engine).
"""
from __future__ import annotations

import math
import os
from pathlib import Path
import time
from typing import NamedTuple

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from repatt_ros.core import compile_notice
from repatt_ros.core.shapes import SHAPE_BOX, SHAPE_DISC
from repatt_ros.core.signals import sense_intensities
from sim_world.bullet.robot import (  # noqa: F401 - re-exported: the world's public names
    BulletRobot, BUMP_DISTANCE, BUMP_MIN_HORIZONTAL, BUMPER_CENTER_HALF_WIDTH, bumper_for_bearing,
    BUMPER_FRONT_HALF_WIDTH, CONTACT_PROCESSING_THRESHOLD, MAX_WHEEL_TORQUE, PLACE_CLEARANCE, URDF_PATH)
from sim_world.engine.simulation import ConservationError
from sim_world.rules import (add_band_time, any_blocked, band_fractions, claims_target, deposit_allowed,
                             emitter_table, finish_allowed, nearest_within, nest_is_obstacle, nest_reach,
                             pickup_allowed, pickup_reach, sense_blocked)
from sim_world.scenario import build_scenario


class _DirectClient(BulletClient):
    """A :class:`BulletClient` on a headless (DIRECT) simulation, connected without ``options``.

    ``BulletClient`` passes ``options=''``, which pybullet's C code splits and prints as
    ``argv[0]=`` on stdout (breaking ``--json`` output); ``connect(DIRECT)`` prints nothing.
    """

    def __init__(self):
        self._shapes = {}
        self._pid = os.getpid()
        self._client = pybullet.connect(pybullet.DIRECT)


GRAVITY = 9.81                # m/s^2
PHYSICS_DT = 1.0 / 120.0      # s, the physics step aimed at (the control period is split evenly: 3
#                               sub-steps at 40 Hz; 1/240 s cost twice the time, and the 5 m drift and
#                               rotation tests of test/worlds/test_bullet_fidelity.py hold at 1/120 s)
SOLVER_ITERATIONS = 10        # Bullet's constraint-solver iterations per sub-step (its default 50 cost
#                               1.5x the time of 20 for 36 robots, 20 1.2x the time of 10, with no change
#                               the fidelity tests see)
CONTACT_BREAKING_THRESHOLD = 1e-3   # m, Bullet keeps a contact point while the shapes are closer than
#                               this (its default 0.02 m kept every caster, 1 mm above the ground, as a
#                               contact to solve: 248 points for 36 robots instead of ~110)
GROUND_FRICTION = 1.0         # lateral friction of the ground (Bullet multiplies the pair's values)
WALL_THICKNESS = 0.2          # m
WALL_HEIGHT = 0.3             # m
OBSTACLE_HEIGHT = 0.3         # m, height of the nest and the obstacles

#: the settings before issue 10 (1/240 s, 20 iterations, Bullet's contact distances), finer and
#: twice as slow: BulletWorld(**FINE_PHYSICS) is what the fidelity tests compare the defaults with
FINE_PHYSICS = {"physics_dt": 1.0 / 240.0, "solver_iterations": 20, "contact_breaking_threshold": 0.02,
                "contact_processing_threshold": None}

#: what the compile notice says the microphones' first call costs when it compiles
MICS_ABOUT = "5 s here, more on a loaded machine"
DEPOSIT_SLACK = 5e-3          # m, slack of the deposit rule (a body resting against the nest)
NEST_CONTACT_INSET = 2e-3     # m, see the module docstring


class BulletObservation(NamedTuple):
    """What every robot senses at the start of a control step (n robots)."""

    x: np.ndarray            # float [n], m, world frame
    y: np.ndarray            # float [n], m
    yaw: np.ndarray          # float [n], rad
    bumpers: tuple           # n tuples of bumper codes pressed during the last step (events:
    #                          released before, pressed now, as the Kobuki reports them)
    targets: tuple           # n float [k_i, 2]: ground targets within V_r in base_link
    #                          (x forward, y left, m), nearest first (ties: lower index)
    target_ids: tuple        # n int [k_i]: their indices
    carried: np.ndarray      # int [n], targets in the load
    processing: np.ndarray   # bool [n], a target is being processed
    intensity: np.ndarray    # float [n, 2], microphone readings, repulsion / attraction


class BulletWorld:
    """A Rep-Att arena in pybullet with its own DIRECT physics client.

    Its arguments:
        params: :class:`repatt_ros.core.params.Params` (world size, nest, robots, targets,
                signal model, control rate ...).
        seed:   seed of the world's generator (default ``params.run.seed``).
        physics_dt: physics step aimed at (s); the control period ``p.dt`` is split into
                ``substeps = round(p.dt / physics_dt)`` equal steps.
        urdf_path, max_wheel_torque: passed to every :class:`BulletRobot` (defaults
                ``URDF_PATH``, ``MAX_WHEEL_TORQUE`` N m).
        solver_iterations, contact_breaking_threshold (m), contact_processing_threshold
                (m, None: Bullet's default): Bullet's settings (defaults ``SOLVER_ITERATIONS``,
                ``CONTACT_BREAKING_THRESHOLD``, ``CONTACT_PROCESSING_THRESHOLD``); the fidelity
                tests compare them with the finer settings of :data:`FINE_PHYSICS`.

    State (world frame): ``target_xy`` float [m, 2] m, ``on_ground`` bool [m],
    ``holder`` int [m] (robot processing or carrying a target, -1 otherwise),
    ``carried`` int [n], ``processing`` bool [n], ``processed`` int [n] (target being
    processed, -1 none), ``speaker`` bool [n, 2], ``delivered`` int, ``steps`` int,
    ``time`` s.  See the module docstring for the step order and contact rules.
    """

    def __init__(self, params, seed: int | None = None, physics_dt: float = PHYSICS_DT,
                 urdf_path: str | Path | None = None, max_wheel_torque: float | None = None,
                 solver_iterations: int = SOLVER_ITERATIONS,
                 contact_breaking_threshold: float = CONTACT_BREAKING_THRESHOLD,
                 contact_processing_threshold: float | None = CONTACT_PROCESSING_THRESHOLD):
        self.params = params
        self.p = params.core()
        self.seed = int(params.run.seed if seed is None else seed)
        self.rng = np.random.default_rng(self.seed)
        self.scenario = scn = build_scenario(params, self.rng, self.seed)
        self.substeps = max(1, int(round(self.p.dt / physics_dt)))
        self.physics_dt = self.p.dt / self.substeps  # s
        self.client = _DirectClient()
        c = self.client
        c.resetSimulation()
        c.setGravity(0.0, 0.0, -GRAVITY)
        c.setTimeStep(self.physics_dt)
        c.setPhysicsEngineParameter(fixedTimeStep=self.physics_dt, numSubSteps=0,
                                    deterministicOverlappingPairs=1,
                                    numSolverIterations=int(solver_iterations),
                                    contactBreakingThreshold=float(contact_breaking_threshold))
        self.ground_id = c.createMultiBody(
            baseMass=0.0, baseCollisionShapeIndex=c.createCollisionShape(pybullet.GEOM_PLANE))
        c.changeDynamics(self.ground_id, -1, lateralFriction=GROUND_FRICTION)
        self.wall_ids = self._make_walls(scn.half_x, scn.half_y)
        accel_step = params.bullet.accel_limit * self.p.dt   # m/s per control step
        self.robots = [BulletRobot(c, float(x), float(y), float(h), urdf_path=urdf_path or URDF_PATH,
                                   max_wheel_torque=(MAX_WHEEL_TORQUE if max_wheel_torque is None
                                                     else max_wheel_torque),
                                   accel_step=accel_step,
                                   contact_processing_threshold=contact_processing_threshold)
                       for x, y, h in zip(scn.robot_x, scn.robot_y, scn.robot_heading)]
        self._robot_index = {r.body: i for i, r in enumerate(self.robots)}   # body id -> robot
        self.nest_id = None
        body_radius = self.robots[0].body_radius
        nest_body = scn.nest_radius + self.p.radius - body_radius - NEST_CONTACT_INSET
        if scn.nest_radius > 0.0 and nest_body > 0.0:
            self.nest_id = self._make_cylinder(0.0, 0.0, nest_body)
        self.obstacle_rows = scn.obstacles     # float [o, 6], as the kinematic worlds see them
        self.obstacle_ids = [self._make_obstacle(row) for row in self.obstacle_rows]
        self.blockers = np.ascontiguousarray(scn.shapes, dtype=float).reshape(-1, 6)   # world.obstacles
        n, m = len(self.robots), len(scn.targets)
        self.target_xy = np.asarray(scn.targets, dtype=float).reshape(m, 2).copy()
        self.on_ground = np.ones(m, dtype=bool)
        self.holder = np.full(m, -1, dtype=np.int64)
        self.carried = np.zeros(n, dtype=np.int64)
        self.processing = np.zeros(n, dtype=bool)
        self.processed = np.full(n, -1, dtype=np.int64)
        self.speaker = np.zeros((n, 2), dtype=bool)
        self.homing = np.zeros(n, dtype=bool)
        self.delivered = 0
        self.steps = 0
        self._ex, self._ey, self._e_on = emitter_table(n, scn.sources)  # robots, then static sources
        self._com_offsets = np.array([r._com_offset for r in self.robots]).reshape(n, 3)
        self._poses: np.ndarray | None = None        # float [n, 3] after the last move, or None
        self._bumpers: list[set] = [set() for _ in range(n)]   # presses during the last step
        self._pressed: list[set] = [set() for _ in range(n)]   # bumpers held down now
        self.band_edges = np.asarray(scn.band_edges, dtype=float)   # m
        self.band_time = np.zeros(len(scn.band_edges) + 1)          # s of robot-time per band
        #: wall time (s) spent in stepSimulation ("physics") and reading the contacts into
        #: bumpers ("contacts") so far: the world's part of a step's time budget
        self.timing = {"physics": 0.0, "contacts": 0.0}

    # ------------------------------------------------------------------ building
    def _make_walls(self, half_x: float, half_y: float) -> list[int]:
        c, t, h = self.client, WALL_THICKNESS, WALL_HEIGHT
        ids = []
        for cx, cy, ex, ey in ((half_x + t / 2, 0.0, t / 2, half_y + t),
                               (-half_x - t / 2, 0.0, t / 2, half_y + t),
                               (0.0, half_y + t / 2, half_x + t, t / 2),
                               (0.0, -half_y - t / 2, half_x + t, t / 2)):
            shape = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[ex, ey, h / 2])
            ids.append(c.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=shape,
                                         basePosition=[cx, cy, h / 2]))
        return ids

    def _make_cylinder(self, x: float, y: float, radius: float) -> int:
        c = self.client
        shape = c.createCollisionShape(pybullet.GEOM_CYLINDER, radius=radius, height=OBSTACLE_HEIGHT)
        return c.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=shape,
                                 basePosition=[x, y, OBSTACLE_HEIGHT / 2])

    def _make_obstacle(self, row) -> int:
        """One static body of an obstacle row (:func:`repatt_ros.core.shapes.obstacle_rows`), the shape's.

        A disc is a cylinder, a box a box, a thick segment a box of its length and thickness
        along it with a cylinder of half its thickness at each end (one compound body).
        """
        code, x0, y0, x1, y1, e = (float(v) for v in row)
        c, h = self.client, OBSTACLE_HEIGHT
        if int(code) == SHAPE_DISC:
            return self._make_cylinder(x0, y0, e)
        if int(code) == SHAPE_BOX:
            shape = c.createCollisionShape(pybullet.GEOM_BOX,
                                           halfExtents=[(x1 - x0) / 2, (y1 - y0) / 2, h / 2])
            return c.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=shape,
                                     basePosition=[(x0 + x1) / 2, (y0 + y1) / 2, h / 2])
        length = math.hypot(x1 - x0, y1 - y0)
        yaw = math.atan2(y1 - y0, x1 - x0)
        half = length / 2
        shape = c.createCollisionShapeArray(
            [pybullet.GEOM_BOX, pybullet.GEOM_CYLINDER, pybullet.GEOM_CYLINDER],
            halfExtents=[[half, e, h / 2], [0, 0, 0], [0, 0, 0]], radii=[0, e, e], lengths=[0, h, h],
            collisionFramePositions=[[0, 0, 0], [-half, 0, 0], [half, 0, 0]])
        return c.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=shape,
                                 basePosition=[(x0 + x1) / 2, (y0 + y1) / 2, h / 2],
                                 baseOrientation=c.getQuaternionFromEuler([0.0, 0.0, yaw]))

    # ------------------------------------------------------------------ access
    @property
    def n_robots(self) -> int:
        return len(self.robots)

    @property
    def n_targets(self) -> int:
        return len(self.target_xy)

    @property
    def time(self) -> float:
        """Return the simulated time, s."""
        return self.steps * self.p.dt

    def place_robot(self, i: int, x: float, y: float, yaw: float) -> None:
        """Put robot ``i`` at rest at (x, y) m, heading ``yaw`` rad (world frame); clears its bumps."""
        self.robots[i].place(x, y, yaw)
        self._poses = None
        self._bumpers[i].clear()
        self._pressed[i].clear()

    def held(self, i: int) -> tuple[int, ...]:
        """Bumper codes of robot ``i`` held down now (after the last sub-step), sorted."""
        return tuple(sorted(self._pressed[i]))

    def poses(self) -> np.ndarray:
        """Return float [n, 3]: x m, y m, yaw rad of every robot's base_link (world frame).

        Read from Bullet once after each move (and after :meth:`place_robot`), the base
        poses of every robot converted together; a copy.
        """
        if self._poses is None:
            get = self.client.getBasePositionAndOrientation
            states = [get(r.body) for r in self.robots]
            com = np.array([s[0] for s in states], dtype=float).reshape(-1, 3)
            qx, qy, qz, qw = np.array([s[1] for s in states], dtype=float).reshape(-1, 4).T
            # the rotation matrix of each unit quaternion, rows r[k, j] (pybullet's order x, y, z, w)
            rot = np.empty((len(com), 3, 3))
            rot[:, 0, 0] = 1.0 - 2.0 * (qy * qy + qz * qz)
            rot[:, 0, 1] = 2.0 * (qx * qy - qz * qw)
            rot[:, 0, 2] = 2.0 * (qx * qz + qy * qw)
            rot[:, 1, 0] = 2.0 * (qx * qy + qz * qw)
            rot[:, 1, 1] = 1.0 - 2.0 * (qx * qx + qz * qz)
            rot[:, 1, 2] = 2.0 * (qy * qz - qx * qw)
            rot[:, 2, 0] = 2.0 * (qx * qz - qy * qw)
            rot[:, 2, 1] = 2.0 * (qy * qz + qx * qw)
            rot[:, 2, 2] = 1.0 - 2.0 * (qx * qx + qy * qy)
            origin = com - np.einsum("nij,nj->ni", rot, self._com_offsets)
            poses = np.empty((len(com), 3))
            poses[:, 0], poses[:, 1] = origin[:, 0], origin[:, 1]
            poses[:, 2] = np.arctan2(rot[:, 1, 0], rot[:, 0, 0])
            self._poses = poses
        return self._poses.copy()

    def velocity(self, i: int) -> tuple[float, float, float]:
        """Robot ``i``'s base velocity now: vx, vy m/s (world frame) and yaw rate rad/s."""
        r = self.robots[i]
        (vx, vy, _), (_, _, wz) = r.client.getBaseVelocity(r.body)
        return vx, vy, wz

    def counts(self) -> dict:
        """Targets on the ground, being processed, carried and delivered, and the total."""
        return {"ground": int(self.on_ground.sum()), "processing": int(self.processing.sum()),
                "carried": int(self.carried.sum()), "delivered": int(self.delivered),
                "total": self.n_targets}

    def check_conservation(self) -> None:
        """Raise :class:`sim_world.engine.simulation.ConservationError` unless targets add up.

        ground + processing + carried + delivered == total.
        """
        k = self.counts()
        if k["ground"] + k["processing"] + k["carried"] + k["delivered"] != k["total"]:
            raise ConservationError(
                f"targets not conserved at t={self.time:.3f} s: ground {k['ground']} + processing "
                f"{k['processing']} + carried {k['carried']} + delivered {k['delivered']} "
                f"!= {k['total']}")

    # ------------------------------------------------------------------ step
    def _pose_xy(self, i: int) -> tuple[float, float]:
        if self._poses is None:
            self.poses()
        return float(self._poses[i, 0]), float(self._poses[i, 1])

    def request_pickup(self, i: int) -> int:
        """Pick up for robot ``i``: the nearest ground target in reach leaves the ground.

        In reach: within ``p.radius + CONTACT_EPS`` of its centre (:mod:`sim_world.rules`).
        Returns the target's index, or -1 (none in reach, or already processing).
        """
        if not pickup_allowed(True, bool(self.processing[i])):
            return -1
        x, y = self._pose_xy(i)
        _, best = nearest_within(self.target_xy[:, 0], self.target_xy[:, 1], self.on_ground, x, y,
                                 pickup_reach(self.p.radius, self.p.pickup_margin))
        if best < 0:
            return -1
        self.on_ground[best] = False
        self.holder[best] = i
        self.processed[i] = best
        self.processing[i] = True
        return best

    def request_finish_pickup(self, i: int) -> bool:
        """Return the processed target of robot ``i`` joins its load; False when none was processed."""
        if not finish_allowed(True, bool(self.processing[i])):
            return False
        self.processing[i] = False
        self.processed[i] = -1
        self.carried[i] += 1
        return True

    def request_deposit(self, i: int) -> int:
        """Deliver robot ``i``'s load if its disc touches the nest; return the count delivered.

        Touching: the centre within ``nest_radius + p.radius + DEPOSIT_SLACK`` of the origin.
        """
        if self.carried[i] == 0:
            return 0
        x, y = self._pose_xy(i)
        reach = nest_reach(self.scenario.nest_radius, self.p.radius, DEPOSIT_SLACK)
        if not deposit_allowed(True, int(self.carried[i]), x, y, reach):
            return 0
        k = int(self.carried[i])
        self.delivered += k
        self.carried[i] = 0
        self.holder[self.holder == i] = -1  # delivered targets have no holder
        return k

    def step(self, cmd) -> None:
        """Advance one control period (``p.dt`` s) under ``cmd``.

        ``cmd`` has ``linear`` (float [n], m/s) and ``angular`` (float [n], rad/s), and
        optionally ``speaker`` (bool [n, 2]), ``pickup``, ``finish_pickup``, ``deposit``
        (bool [n]) and ``state`` (int [n]): a :class:`repatt_ros.core.policy.Command` fits.
        A missing field means no requests, speakers as they were, no robot homing.
        """
        n = self.n_robots
        pickup = getattr(cmd, "pickup", None)
        finish = getattr(cmd, "finish_pickup", None)
        deposit = getattr(cmd, "deposit", None)
        speaker = getattr(cmd, "speaker", None)
        state = getattr(cmd, "state", None)
        for i in range(n):
            if pickup is not None and pickup[i]:
                self.request_pickup(i)
            if finish is not None and finish[i]:
                self.request_finish_pickup(i)
            if deposit is not None and deposit[i]:
                self.request_deposit(i)
        if speaker is not None:
            self.speaker[:] = np.asarray(speaker, dtype=bool).reshape(n, 2)
        self.homing[:] = False if state is None else ~nest_is_obstacle(np.asarray(state).reshape(n))
        driving = [float(v) != 0.0 for v in cmd.linear]
        for i, robot in enumerate(self.robots):
            robot.apply_cmd(float(cmd.linear[i]), float(cmd.angular[i]))
            self._bumpers[i].clear()
        index = self._robot_index
        pressed = self._pressed
        ground = self.ground_id
        step_simulation, contact_points = self.client.stepSimulation, self.client.getContactPoints
        clock = time.perf_counter
        for _ in range(self.substeps):
            t0 = clock()
            step_simulation()
            t1 = clock()
            # one query for every contact of the world; only robots touching something but
            # the ground are looked at (the same contacts a per-robot query returns)
            touching: dict[int, list] = {}
            for cp in contact_points():
                a, b = cp[1], cp[2]
                if a == ground or b == ground:
                    continue
                if a in index:
                    touching.setdefault(index[a], []).append(cp)
                if b in index:
                    touching.setdefault(index[b], []).append(cp)
            for i in range(n):
                now = set()
                if i in touching and driving[i]:      # only a forward move is refused
                    allowed = (self.nest_id,) if self.homing[i] and self.nest_id is not None else ()
                    now = set(self.robots[i].bumper_events(self, allowed, touching[i], ahead=True))
                self._bumpers[i] |= now - pressed[i]     # presses: released before, pressed now
                pressed[i] = now
            self.timing["physics"] += t1 - t0
            self.timing["contacts"] += clock() - t1
        self._poses = None
        self.steps += 1
        if len(self.scenario.sources):
            self._add_band_time()

    def _add_band_time(self) -> None:
        """Credit one control period to each robot's distance band from the first static source.

        After the move, as the fast engine does.
        """
        poses = self.poses()
        add_band_time(np.ascontiguousarray(poses[:, 0]), np.ascontiguousarray(poses[:, 1]),
                      float(self.scenario.sources[0, 0]), float(self.scenario.sources[0, 1]),
                      self.band_edges, self.band_time, self.p.dt)

    def band_fractions(self) -> list[float]:
        """Share of robot-time spent in each band (< e0, [e0, e1), ..., >= e_last).

        [] without a static source.
        """
        return band_fractions(self.band_time, self.band_time.sum())

    # ------------------------------------------------------------------ observe
    def observe(self) -> BulletObservation:
        """Every robot's observation now (see :class:`BulletObservation`).

        Microphones: :func:`repatt_ros.core.signals.sense_intensities` at the robots' current
        positions, from the robots' speakers of the last :meth:`step` and the static
        sources; each call is one reading (the noisy model draws from the world's generator).
        """
        n = self.n_robots
        poses = self.poses()
        x = np.ascontiguousarray(poses[:, 0])
        y = np.ascontiguousarray(poses[:, 1])
        yaw = np.ascontiguousarray(poses[:, 2])
        self._ex[:n] = x
        self._ey[:n] = y
        self._e_on[:n] = self.speaker
        intensity = np.zeros((n, 2))
        args = (x, y, self._ex, self._ey, self._e_on, True, self.p, self.rng, intensity)
        if self.p.block_sound:          # world.obstacles_block_sound (sim_world.rules.sense_blocked)
            sense, args = sense_blocked, args + (self.blockers,)
        else:
            sense = sense_intensities
        compile_notice.announce_call(sense, args, "the pybullet world's microphones", MICS_ABOUT)
        sense(*args)
        targets, ids = self._claimed(*self._visible_targets(x, y, yaw))
        return BulletObservation(
            x=x, y=y, yaw=yaw, bumpers=tuple(tuple(sorted(b)) for b in self._bumpers),
            targets=tuple(targets), target_ids=tuple(ids), carried=self.carried.copy(),
            processing=self.processing.copy(), intensity=intensity)

    def _claimed(self, targets: list, ids: list) -> tuple[list, list]:
        """Apply ``world.target_claims`` (:func:`sim_world.rules.claims_target`) to the visible targets.

        Robots in index order: each loses the targets claimed before it this step, then
        claims its nearest one (unless processing or full).  Without claims: unchanged.
        """
        if not self.p.target_claims:
            return targets, ids
        claimed: set = set()
        for i in range(len(ids)):
            if claimed and len(ids[i]):
                keep = np.array([t not in claimed for t in ids[i]], dtype=bool)
                targets[i], ids[i] = targets[i][keep], ids[i][keep]
            if len(ids[i]) and claims_target(True, bool(self.processing[i]), int(self.carried[i]),
                                             self.p.capacity):
                claimed.add(int(ids[i][0]))
        return targets, ids

    def _visible_targets(self, x: np.ndarray, y: np.ndarray, yaw: np.ndarray) -> tuple[list, list]:
        """Ground targets within V_r of each robot at (x, y, yaw) (float [n] each, world frame).

        Returns (targets, ids): per robot a float [k_i, 2] in base_link (x forward, y left, m),
        nearest first (ties to the lower index), and the int [k_i] of their indices.  One
        [n, m] distance array for the n robots and m ground targets; only a robot that sees
        something is looked at further (the same numbers as a per-robot search).
        """
        ground = np.flatnonzero(self.on_ground)
        gx, gy = self.target_xy[ground, 0], self.target_xy[ground, 1]
        dx = gx[None, :] - x[:, None]
        dy = gy[None, :] - y[:, None]
        d2 = dx * dx + dy * dy
        seen = d2 <= self.p.view_range * self.p.view_range
        if self.p.block_sight:          # world.obstacles_block_sight: what an obstacle hides is not seen
            hidden = getattr(any_blocked, "py_func", any_blocked)
            for i, t in zip(*np.nonzero(seen)):
                seen[i, t] = not hidden(self.blockers, x[i], y[i], gx[t], gy[t])
        none_xy, none_ids = np.empty((0, 2)), ground[:0]
        targets, ids = [none_xy] * len(x), [none_ids] * len(x)
        for i in np.flatnonzero(seen.any(axis=1)):
            s_i = seen[i]
            order = np.argsort(d2[i][s_i], kind="stable")
            c, s = math.cos(yaw[i]), math.sin(yaw[i])
            sx, sy = dx[i][s_i][order], dy[i][s_i][order]
            targets[i] = np.stack([c * sx + s * sy, -s * sx + c * sy], axis=1)
            ids[i] = ground[s_i][order]
        return targets, ids

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        """Disconnect the physics client (the world is unusable afterwards)."""
        if getattr(self, "client", None) is not None:
            try:
                self.client.disconnect()
            except pybullet.error:
                pass
            self.client = None

    def __enter__(self) -> "BulletWorld":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
