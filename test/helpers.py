"""Helpers the tests share (import them: ``from helpers import small, wait_until``).

Fixtures live in ``conftest.py``; plain functions live here, so no test imports
``conftest``.  ``test/`` is on ``sys.path`` through ``pythonpath`` in setup.cfg.
"""
from __future__ import annotations

import math
import time

import numpy as np

from repatt_ros.core.frames import base_twist, quaternion_from_yaw
from repatt_ros.core.params import load_params, SCHEMA, Spec
from repatt_ros.ros.wire.protocol import new_odometry
from repatt_ros.ros.wire.topics import BASE_FRAME, classes


def small(**overrides):
    """Params of a small quick world (8 robots, 40 targets, 20 m), plus overrides."""
    base = {"world.robots": 8, "world.targets": 40, "world.size": 20.0}
    base.update({k.replace("__", "."): v for k, v in overrides.items()})
    return load_params(overrides=base)


def wait_until(cond, timeout=120.0, what=None):
    """Poll ``cond()`` every 5 ms until it is true; AssertionError after ``timeout`` s of wall time.

    The default is generous (CI runs on a loaded 2-core machine): a condition that comes true
    returns at once, so only a failing test pays the timeout.
    """
    end = time.time() + timeout
    while time.time() < end:
        if cond():
            return True
        time.sleep(0.005)
    raise AssertionError(
        f"timed out waiting for {what or 'the condition on line %d' % cond.__code__.co_firstlineno}")


def service_answer(send, timeout=120.0, resend=10.0, what="a service answer", spin=None):
    """Return the result of the future ``send()`` gives (a service call), asking again every ``resend`` s.

    A service found by discovery may not yet have matched both of its DDS endpoints with
    the client's: a request can go unanswered, and rmw_fastrtps drops a response whose
    reader has not matched within 100 ms (a loaded machine).  So the call is sent again
    until one answer comes (only for idempotent requests: get, describe, set to the same
    values); AssertionError after ``timeout`` s.  ``spin()``: called while waiting (None:
    the client's node is spun by another thread).
    """
    end = time.time() + timeout
    while time.time() < end:
        future = send()
        again = min(end, time.time() + resend)
        while time.time() < again:
            if spin is not None:
                spin()
            if future.done():
                return future.result()
            time.sleep(0.005)
    raise AssertionError(f"timed out waiting for {what}")


class SpinThread:
    """Spin ``executor`` (with ``nodes`` added) in a daemon thread until :meth:`close`.

    ``Executor.shutdown()`` from another thread while ``spin()`` runs races with it: a guard
    condition destroyed under the waiting thread raises there (seen on a loaded machine).
    So the thread spins ``spin_once`` until told to stop, and :meth:`close` shuts the
    executor down only once the thread has ended.  ``ex`` and ``thread`` are public.
    """

    def __init__(self, executor, nodes=()):
        import threading
        self.ex = executor
        for n in nodes:
            executor.add_node(n)
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        while not self._stop.is_set():
            self.ex.spin_once(timeout_sec=0.05)

    def close(self, timeout: float = 120.0) -> None:
        """Stop spinning (the thread ends after the callback it runs; a loaded machine is slow), shut down."""
        self._stop.set()
        self.thread.join(timeout)
        self.ex.shutdown()


class WallTicks:
    """A steady-clock timer on ``node`` that counts its calls: proof that an executor ran.

    A test that checks that *nothing* happens waits for ticks instead of sleeping: after
    :meth:`wait` (k), the executor that spins ``node`` has served k more periods of wall
    time, so every callback of its other nodes that was due in them (a timer, a message
    that arrived) has run; a fixed ``time.sleep`` proves nothing when that executor is
    starved of CPU.  ``period`` in s; rclpy is imported here, not by the core tests.
    """

    def __init__(self, node, period: float):
        from rclpy.clock import Clock, ClockType
        self.node, self.period, self.count = node, float(period), 0
        self.timer = node.create_timer(self.period, self._tick,
                                       clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _tick(self):
        self.count += 1

    def wait(self, k: int, timeout: float = 120.0) -> None:
        """Return after k more calls (AssertionError after ``timeout`` s of wall time)."""
        target = self.count + k
        wait_until(lambda: self.count >= target, timeout, f"{k} ticks of {self.period:g} s")

    def close(self) -> None:
        self.node.destroy_timer(self.timer)


# --- microphone test signals (16 kHz, 1/40 s periods: tones on FFT bins) ----------------

RATE = 16000
N = 400                       # samples per 1/40 s period at 16 kHz
BANDS = "1000:400,3000:400"   # repulsion 800..1200 Hz, attraction 2800..3200 Hz
S2 = math.sqrt(2.0)


def tone(freq, amp, n, rate=RATE):
    return amp * np.sin(2 * np.pi * freq * np.arange(n) / rate)


def nyquist_square(amp, n):
    """+amp, -amp, ...: RMS exactly amp (and exact in int16 for amp = 2**-k)."""
    return amp * np.where(np.arange(n) % 2 == 0, 1.0, -1.0)


def two_tone_signal():
    """30 periods: both tones, then 1000 Hz alone, then 3000 Hz alone (10 periods each)."""
    n = 10 * N
    a = tone(1000, 0.3, n) + tone(3000, 0.1, n)
    return np.concatenate([a, tone(1000, 0.3, n), tone(3000, 0.1, n)])


#: hand-computed (rms, repulsion, attraction) of the three parts of two_tone_signal, gain 1
TWO_TONE_EXPECTED = [(math.sqrt(0.3 ** 2 / 2 + 0.1 ** 2 / 2), 0.3 / S2, 0.1 / S2),
                     (0.3 / S2, 0.3 / S2, 0.0),
                     (0.1 / S2, 0.0, 0.1 / S2)]


def assert_engine_matches_reference(p, seed: int, steps: int) -> None:
    """Step the engine and the reference world of params ``p`` side by side for ``steps`` steps.

    Every step: the poses (x m, y m, heading rad) of every robot bit-identical and the same
    delivered count; at the end the same targets on the ground.  The run must have gone
    through bumps and pick-ups, or the comparison proved little.
    """
    from sim_world.engine.reference import ReferenceWorld
    from sim_world.engine.simulation import Simulation
    sim = Simulation(p, seed=seed)
    ref = ReferenceWorld(p, seed=seed)
    bumps = picks = 0
    for k in range(1, steps + 1):
        sim.advance_to(k * sim.core.dt)
        a = ref.step()
        b = np.column_stack([sim.world.px, sim.world.py, sim.world.heading])
        assert np.array_equal(a, b), f"diverged at step {k}"
        assert ref.delivered == sim.delivered
        bumps += int(sim.world.bumped.sum())
        picks += int(sim.cmd.pickup.sum())
    assert ref.on_ground.tolist() == sim.world.alive.tolist()
    assert bumps > 0 and picks > 0    # the comparison went through contacts and pick-ups


def observation_messages(obs, i: int, time, velocity: tuple[float, float, float],
                         lockstep: bool = True, odom=None) -> list:
    """Test-only: the rclpy-message twin of :func:`repatt_ros.ros.wire.protocol.observation_cdr`.

    Return robot ``i``'s messages of one observation, [(topic, message), ...].

    In ``INPUTS`` order (odom last; ``bumper_events`` decides the number of bumper messages).

    ``obs``: a :class:`sim_world.bullet.world.BulletObservation` (x, y, yaw [n] in the
    world frame = robot i's odom; intensity [n, 2]; bumpers; targets [k_i, 2] in base_link;
    carried; processing); ``velocity``: robot i's (vx, vy m/s world frame, yaw rate rad/s);
    ``odom``: a reused Odometry to fill (``encode_odometry``; a new one has robot i's
    frames ``robot_<i>/odom``, ``robot_<i>/base_link``, and so have the targets).
    """
    from repatt_ros.ros.wire import protocol, topics
    if odom is None:
        odom = protocol.new_odometry(topics.robot_frame_prefix(i))
    out = [(topics.MIC_REPULSION, encode_mic(obs.intensity[i, 0])),
           (topics.MIC_ATTRACTION, encode_mic(obs.intensity[i, 1]))]
    out += [(topics.BUMPER, encode_bumper(side, state))
            for side, state in protocol.bumper_events(obs.bumpers[i], lockstep)]
    out += [(topics.TARGETS, encode_targets(obs.targets[i], time, odom.child_frame_id)),
            (topics.CARRIED, encode_carried(obs.carried[i])),
            (topics.PROCESSING, encode_processing(obs.processing[i])),
            (topics.ODOM, encode_odometry(float(obs.x[i]), float(obs.y[i]), float(obs.yaw[i]),
                                          velocity, time, odom))]
    return out


def new_outputs() -> dict:
    """Test-only: one message of each of ``OUTPUTS``, to fill with :func:`encode_decision` and reuse."""
    from repatt_ros.ros.wire import topics
    every = topics.message_types()
    return {t: every[t]() for t in topics.OUTPUTS}


def encode_decision(d, msgs: dict | None = None) -> dict:
    """Test-only: the four output messages {topic: msg} (``OUTPUTS`` order) of ``d`` (rclpy objects).

    A :class:`repatt_ros.core.robot_controller.Decision`; fills ``msgs`` (from :func:`new_outputs`) or new
    ones.
    """
    from repatt_ros.ros.wire import protocol, topics
    msgs = new_outputs() if msgs is None else msgs
    encode_cmd_vel(d.linear, d.angular, msgs[topics.CMD_VEL])
    encode_flags(d.speaker, msgs[topics.SPEAKER])
    protocol.encode_state(d.state, msgs[topics.STATE])
    encode_flags(d.requests, msgs[topics.REQUESTS])
    return msgs


# ---------------------------------------------------------------------------- test-only codec
# Message builders no node needs: the world and the controllers publish CDR bytes or fill
# reused messages (repatt_ros.ros.wire.protocol, .cdr); the tests build rclpy messages with these.
def encode_mic(intensity: float) -> object:
    """One microphone reading (linear intensity units) of one signal type."""
    return classes.Float32(data=float(intensity))


def encode_bumper(bumper: int, state: int) -> object:
    """Return a Kobuki BumperEvent as ``data = [bumper, state]``."""
    return classes.UInt8MultiArray(data=[int(bumper), int(state)])


def encode_targets(points, time, frame: str = BASE_FRAME) -> object:
    """Encode the visible targets as poses with identity orientation, stamped ``time``.

    ``points``: an iterable of (x, y) m in the robot's base frame ``frame``.
    """
    msg = classes.PoseArray()
    msg.header.stamp, msg.header.frame_id = time, frame
    for bx, by in points:
        pose = classes.Pose()
        pose.position.x, pose.position.y = float(bx), float(by)
        pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


def encode_carried(carried: int) -> object:
    return classes.Int32(data=int(carried))


def encode_processing(processing: bool) -> object:
    return classes.Bool(data=bool(processing))


def encode_odometry(x: float, y: float, yaw: float, velocity: tuple[float, float, float],
                    time, msg=None) -> object:
    """Encode a pose and a velocity as an Odometry whose twist is in ``base_link`` (forward, left).

    Pose: x, y m, yaw rad in ``odom``; ``velocity``: vx, vy m/s in ``odom``, yaw rate rad/s.
    Fills ``msg`` (from :func:`new_odometry`; building one costs ~45 us in rclpy) or a new one.
    """
    msg = new_odometry() if msg is None else msg
    msg.header.stamp = time
    p = msg.pose.pose
    p.position.x, p.position.y = float(x), float(y)
    p.orientation.z, p.orientation.w = quaternion_from_yaw(yaw)
    tw = msg.twist.twist                             # base_link: forward, left
    tw.linear.x, tw.linear.y, tw.angular.z = base_twist(yaw, velocity)
    return msg


def encode_cmd_vel(linear: float, angular: float, msg=None) -> object:
    """linear.x m/s, angular.z rad/s (fills ``msg`` or a new Twist)."""
    msg = classes.Twist() if msg is None else msg
    msg.linear.x = linear
    msg.angular.z = angular
    return msg


def encode_flags(flags, msg=None) -> object:
    """Encode ``speaker`` or ``requests`` flags as 0/1 values (fills ``msg`` or a new one).

    ``speaker``: [repulsion on, attraction on]; ``requests``: [pickup, finish_pickup, deposit].
    """
    msg = classes.UInt8MultiArray() if msg is None else msg
    msg.data = list(flags)
    return msg


class CheckSpy:
    """Test-only: records the key of every ``Spec.check`` call (monkeypatched onto the class)."""

    def __init__(self, monkeypatch):
        self.keys: list[str] = []
        check = Spec.check

        def spy(spec, key, value):
            self.keys.append(key)
            return check(spec, key, value)
        monkeypatch.setattr(Spec, "check", spy)

    def schema(self) -> list[str]:
        """Return the checks of Rep-Att keys (``section.key``) so far."""
        return [k for k in self.keys if k.partition(".")[0] in SCHEMA]
