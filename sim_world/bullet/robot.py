"""One Turtlebot2 / Kobuki body in pybullet: wheel motors, pose and the three front bumpers.

No ROS import.  :class:`BulletRobot` lives in a :class:`pybullet_utils.bullet_client.BulletClient`
that :class:`sim_world.bullet.world.BulletWorld` owns; frames and units as there (world
frame metres, radians; ``base_link`` x forward, y left; a bearing counter-clockwise from
forward).  The model is ``sim_world/bullet/urdf/turtlebot2.urdf``.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from repatt_ros.core.frames import BUMPER_CENTER, BUMPER_LEFT, BUMPER_RIGHT

URDF_PATH = Path(__file__).resolve().parent / "urdf" / "turtlebot2.urdf"

LEFT_WHEEL_JOINT = "wheel_left_joint"
RIGHT_WHEEL_JOINT = "wheel_right_joint"
LEFT_WHEEL_LINK = "wheel_left_link"

MAX_WHEEL_TORQUE = 0.2        # N m, force limit of each wheel's velocity motor: 5.7 N at the rim,
#                               below the wheel's traction (friction 1 x about 9.7 N load while
#                               accelerating), so the wheels do not slip (a slipping pair yaws the
#                               robot in Bullet): 0 to 0.605 m/s in about 0.13 s
CONTACT_PROCESSING_THRESHOLD = 0.0  # m, contacts farther apart than this are not solved (speculative
#                               contacts off); a bump counts from BUMP_DISTANCE anyway
PLACE_CLEARANCE = 1e-4        # m, a placed robot's wheels start this far above the ground

# Bumper sectors, by the bearing (rad, base_link, left positive) of a contact:
#   CENTER  |bearing| <= BUMPER_CENTER_HALF_WIDTH                 (-30 deg .. 30 deg)
#   LEFT    BUMPER_CENTER_HALF_WIDTH < bearing <= BUMPER_FRONT_HALF_WIDTH   (30 .. 100 deg)
#   RIGHT   -BUMPER_FRONT_HALF_WIDTH <= bearing < -BUMPER_CENTER_HALF_WIDTH (-100 .. -30 deg)
# Contacts further back than BUMPER_FRONT_HALF_WIDTH press nothing (the Kobuki's
# bumpers cover its front only).  BUMPER_BEARING (+45, 0, -45 deg) lies in each sector.
BUMPER_CENTER_HALF_WIDTH = math.radians(30.0)
BUMPER_FRONT_HALF_WIDTH = math.radians(100.0)
BUMP_DISTANCE = 1e-3          # m, a contact point counts when its signed distance is below this
BUMP_MIN_HORIZONTAL = 0.5     # a contact counts when its normal's horizontal part is at least this


def bumper_for_bearing(bearing: float) -> int | None:
    """Bumper (LEFT / CENTER / RIGHT) a contact at ``bearing`` (rad, base_link) presses, or None."""
    b = math.atan2(math.sin(bearing), math.cos(bearing))
    if abs(b) <= BUMPER_CENTER_HALF_WIDTH:
        return BUMPER_CENTER
    if BUMPER_CENTER_HALF_WIDTH < b <= BUMPER_FRONT_HALF_WIDTH:
        return BUMPER_LEFT
    if -BUMPER_FRONT_HALF_WIDTH <= b < -BUMPER_CENTER_HALF_WIDTH:
        return BUMPER_RIGHT
    return None


class BulletRobot:
    """One Turtlebot2 body in ``client`` (a :class:`BulletClient`).

    Joint and link indices are looked up by name; the wheel radius ``r`` (m) and
    separation ``b`` (m) and the body radius (m) are read from the loaded model, so
    the URDF is their one source.

    Its arguments:
        client:    the physics client the body lives in.
        x, y, yaw: initial pose (world frame, m, rad).
        urdf_path: the model (default ``sim_world/bullet/urdf/turtlebot2.urdf``).
        max_wheel_torque: force limit (N m) of each wheel's velocity motor.
        accel_step: largest change of the linear speed per command, m/s.
        contact_processing_threshold: m, Bullet's per-link setting (None: Bullet's default).
    """

    def __init__(self, client: BulletClient, x: float = 0.0, y: float = 0.0, yaw: float = 0.0,
                 urdf_path: str | Path = URDF_PATH, max_wheel_torque: float = MAX_WHEEL_TORQUE,
                 accel_step: float = math.inf,
                 contact_processing_threshold: float | None = CONTACT_PROCESSING_THRESHOLD):
        self.client = client
        self.max_wheel_torque = float(max_wheel_torque)
        self.accel_step = float(accel_step)  # m/s, largest change of the linear speed per command
        self.linear = 0.0                     # m/s, the smoothed linear speed last applied
        self.body = client.loadURDF(str(urdf_path), basePosition=[x, y, 0.0],
                                    flags=pybullet.URDF_USE_INERTIA_FROM_FILE
                                    | pybullet.URDF_USE_IMPLICIT_CYLINDER)
        self.joint_index: dict[str, int] = {}
        self.link_index: dict[str, int] = {"base_link": -1}
        for j in range(client.getNumJoints(self.body)):
            info = client.getJointInfo(self.body, j)
            self.joint_index[info[1].decode()] = j
            self.link_index[info[12].decode()] = j  # a joint's child link shares its index
        self.left_wheel = self._joint(LEFT_WHEEL_JOINT)
        self.right_wheel = self._joint(RIGHT_WHEEL_JOINT)
        # geometry from the model: wheel axles' y (parent frame), wheel and body radii
        y_left = client.getJointInfo(self.body, self.left_wheel)[14][1]
        y_right = client.getJointInfo(self.body, self.right_wheel)[14][1]
        self.wheel_separation = abs(y_left - y_right)  # m
        self.wheel_radius = self._shape_radius(self.link_index[LEFT_WHEEL_LINK], pybullet.GEOM_SPHERE)  # m
        self.body_radius = self._shape_radius(-1, pybullet.GEOM_CYLINDER)  # m
        self._com_offset = np.asarray(client.getDynamicsInfo(self.body, -1)[3], dtype=float)
        contacts = ({} if contact_processing_threshold is None else
                    {"contactProcessingThreshold": float(contact_processing_threshold)})
        for link in self.link_index.values():
            client.changeDynamics(self.body, link, linearDamping=0.0, angularDamping=0.0, **contacts)
        self.place(x, y, yaw)

    def _joint(self, name: str) -> int:
        try:
            return self.joint_index[name]
        except KeyError:
            raise KeyError(f"joint {name!r} not in the model; joints are "
                           f"{', '.join(self.joint_index)}") from None

    def _shape_radius(self, link: int, geom: int) -> float:
        """Radius (m) of the first collision shape of type ``geom`` (sphere or cylinder) of ``link``."""
        for shape in self.client.getCollisionShapeData(self.body, link):
            if shape[2] == geom:
                # dimensions: sphere (radius, ...), cylinder (length, radius, 0)
                return float(shape[3][0] if geom == pybullet.GEOM_SPHERE else shape[3][1])
        raise ValueError(f"link {link} of the model has no collision shape of type {geom}")

    # ------------------------------------------------------------------ commands
    def wheel_rates(self, linear: float, angular: float) -> tuple[float, float]:
        """(left, right) wheel rates (rad/s) of a differential drive: ``(v -+ w b / 2) / r``."""
        half = 0.5 * angular * self.wheel_separation
        return (linear - half) / self.wheel_radius, (linear + half) / self.wheel_radius

    def apply_cmd(self, linear: float, angular: float) -> None:
        """Drive at ``linear`` m/s forward and ``angular`` rad/s counter-clockwise (velocity motors).

        The linear speed moves towards ``linear`` by at most ``accel_step`` m/s per call
        (one call per control step: the velocity smoother); ``angular`` is applied as given.
        """
        v = min(max(float(linear), self.linear - self.accel_step), self.linear + self.accel_step)
        self.linear = v
        left, right = self.wheel_rates(v, float(angular))
        self.client.setJointMotorControlArray(
            self.body, [self.left_wheel, self.right_wheel], pybullet.VELOCITY_CONTROL,
            targetVelocities=[left, right], forces=[self.max_wheel_torque] * 2)

    def place(self, x: float, y: float, yaw: float) -> None:
        """Put the robot at rest at (x, y) m, heading ``yaw`` rad, wheels on the ground."""
        c = self.client
        orn = c.getQuaternionFromEuler([0.0, 0.0, yaw])
        rot = np.asarray(c.getMatrixFromQuaternion(orn)).reshape(3, 3)
        com = np.array([x, y, PLACE_CLEARANCE]) + rot @ self._com_offset
        c.resetBasePositionAndOrientation(self.body, com.tolist(), orn)
        c.resetBaseVelocity(self.body, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        for j in (self.left_wheel, self.right_wheel):
            c.resetJointState(self.body, j, 0.0, 0.0)
        self.linear = 0.0
        self.apply_cmd(0.0, 0.0)

    # ------------------------------------------------------------------ sensors
    def _frame(self):
        """(origin of base_link, float [3], m; rotation matrix, float [3, 3]) in the world frame."""
        com, orn = self.client.getBasePositionAndOrientation(self.body)
        rot = np.asarray(self.client.getMatrixFromQuaternion(orn)).reshape(3, 3)
        return np.asarray(com) - rot @ self._com_offset, rot

    def pose(self) -> tuple[float, float, float]:
        """(x m, y m, yaw rad) of base_link in the world frame (yaw of its forward axis)."""
        origin, rot = self._frame()
        return float(origin[0]), float(origin[1]), math.atan2(rot[1, 0], rot[0, 0])

    def tilt(self) -> float:
        """Angle (rad) between the robot's up axis and the world's: 0 when upright."""
        _, rot = self._frame()
        return math.acos(max(-1.0, min(1.0, rot[2, 2])))

    def contact_bearings(self, ignore_bodies=(), contacts=None) -> list[tuple[float, int]]:
        """(bearing rad in base_link, other body id) of every touching contact of this robot.

        The bearing is that of the direction from the robot towards the obstacle (minus
        the contact normal, which points from the obstacle to the robot).  Contacts with
        bodies in ``ignore_bodies``, farther apart than ``BUMP_DISTANCE`` or with a mostly
        vertical normal are left out.  ``contacts``: this robot's contact points when the
        caller already has them (pybullet's getContactPoints tuples), else they are queried.
        """
        if contacts is None:
            contacts = self.client.getContactPoints(bodyA=self.body)
        if not contacts:
            return []
        _, _, yaw = self.pose()
        out = []
        for cp in contacts:
            other = cp[2] if cp[1] == self.body else cp[1]
            if other == self.body or other in ignore_bodies or cp[8] > BUMP_DISTANCE:
                continue
            nx, ny = cp[7][0], cp[7][1]  # normal on B, pointing from B to A
            if cp[1] != self.body:
                nx, ny = -nx, -ny
            if math.hypot(nx, ny) < BUMP_MIN_HORIZONTAL:
                continue
            out.append((math.atan2(-ny, -nx) - yaw, other))
        return out

    def bumper_events(self, world, ignore_bodies=(), contacts=None, ahead: bool = False) -> list[int]:
        """Bumper codes (LEFT=0, CENTER=1, RIGHT=2, sorted, unique) pressed now.

        ``world`` is any object with a ``ground_id`` (the ground's body id, never a bump);
        contacts with ``ignore_bodies`` press nothing either.  Sectors: see
        :func:`bumper_for_bearing`; rear contacts press nothing.  ``contacts``: as for
        :meth:`contact_bearings`.  ``ahead``: only contacts a forward move drives into
        (bearing within +-90 degrees), not those the side bumpers reach beyond.
        """
        ignore = {world.ground_id, *ignore_bodies}
        pressed = {bumper_for_bearing(b) for b, _ in self.contact_bearings(ignore, contacts)
                   if not ahead or math.cos(b) > 0.0}
        pressed.discard(None)
        return sorted(pressed)
