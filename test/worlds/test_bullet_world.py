"""The pybullet world: drive, bumpers, acoustics, target bookkeeping, determinism, isolation."""
import math

import numpy as np
import pytest

pytest.importorskip("pybullet")

from repatt_ros.core.frames import (bump_normal, BUMPER_BEARING, BUMPER_CENTER,  # noqa: E402
                                    BUMPER_LEFT, BUMPER_RIGHT, to_odom)
from repatt_ros.core.params import load_params  # noqa: E402
from repatt_ros.core.policy import (controller_step, HOMING, make_command,  # noqa: E402
                                    make_controller_state, make_observation, SEARCHING)
from sim_world.bullet.world import BulletWorld, bumper_for_bearing  # noqa: E402

SMALL = {"world.robots": 2, "world.targets": 4, "world.size": 10.0}


def small_params(**extra):
    return load_params(overrides={**SMALL, **extra})


@pytest.fixture
def world():
    w = BulletWorld(small_params(), seed=3)
    yield w
    w.close()


def park_others(w, keep=0):
    """Move every robot but ``keep`` to the arena's corners, out of the way."""
    corners = [(-4.0, -4.0), (-4.0, 4.0), (4.0, -4.0), (4.0, 4.0)]
    for j in range(w.n_robots):
        if j != keep:
            w.place_robot(j, *corners[j % 4], 0.0)


def run(w, cmd, steps):
    """Run ``steps`` control steps; return the bumper tuples of robot 0 observed after each."""
    seen = []
    for _ in range(steps):
        w.step(cmd)
        seen.append(w.observe().bumpers[0])
    return seen


# (a) differential drive ---------------------------------------------------------------

def test_straight_drive_covers_speed_times_time_and_stays_upright(world):
    park_others(world)
    yaw = 0.3
    world.place_robot(0, -2.0, -1.0, yaw)
    cmd = make_command(world.n_robots)
    cmd.linear[0] = 0.605
    for _ in range(80):  # 2 s at 40 Hz
        world.step(cmd)
    x, y, h = world.robots[0].pose()
    along = (x + 2.0) * math.cos(yaw) + (y + 1.0) * math.sin(yaw)
    across = -(x + 2.0) * math.sin(yaw) + (y + 1.0) * math.cos(yaw)
    assert along == pytest.approx(1.21, rel=0.05)
    assert abs(across) < 0.02
    assert abs(h - yaw) < 0.02
    assert world.robots[0].tilt() < 0.02
    assert world.time == pytest.approx(2.0)


def test_rotation_in_place(world):
    park_others(world)
    world.place_robot(0, -2.0, -1.0, 0.0)
    cmd = make_command(world.n_robots)
    cmd.angular[0] = 1.57
    for _ in range(40):  # 1 s
        world.step(cmd)
    x, y, h = world.robots[0].pose()
    assert h == pytest.approx(1.57, rel=0.10)
    assert math.hypot(x + 2.0, y + 1.0) < 0.03
    assert world.robots[0].tilt() < 0.02


def test_wheel_rates_are_differential_drive(world):
    r = world.robots[0]
    assert r.wheel_radius == pytest.approx(0.035)
    assert r.wheel_separation == pytest.approx(0.23)
    assert r.body_radius == pytest.approx(0.178)
    left, right = r.wheel_rates(0.5, 1.0)
    assert left == pytest.approx((0.5 - 0.115) / 0.035)
    assert right == pytest.approx((0.5 + 0.115) / 0.035)


# (b) bumpers ---------------------------------------------------------------------------

def test_bumper_sectors_contain_the_bumper_bearings():
    for code, bearing in BUMPER_BEARING.items():
        assert bumper_for_bearing(bearing) == code
    assert bumper_for_bearing(math.radians(150.0)) is None
    assert bumper_for_bearing(math.radians(-150.0)) is None


@pytest.mark.parametrize("yaw, expected", [(0.0, BUMPER_CENTER),
                                           (-math.pi / 4, BUMPER_LEFT),   # wall on its left front
                                           (math.pi / 4, BUMPER_RIGHT)])  # wall on its right front
def test_driving_into_the_east_wall_presses_the_right_bumper(world, yaw, expected):
    park_others(world)
    world.place_robot(0, 4.0, 0.0, yaw)  # the wall's inner face is at x = 5
    cmd = make_command(world.n_robots)
    cmd.linear[0] = 0.605
    seen, held = [], []
    for _ in range(100):
        world.step(cmd)
        seen.append(world.observe().bumpers[0])
        held.append(world.held(0))
    first = next((k for k, b in enumerate(seen) if b), None)
    assert first is not None, "the robot never touched the wall"
    assert seen[first] == (expected,)
    # pushing on for 0.5 s: the same bumper held down, and no second event (an event when it
    # goes down, not every step).  (Pushing on for seconds at 45 degrees, the wall's friction
    # turns the robot towards it, by about 8 degrees a second, until the centre bumper takes over.)
    assert all(h == (expected,) for h in held[first:first + 20]), held[first:first + 20]
    assert not any(seen[first + 1:first + 20]), seen[first:first + 20]
    x, _, _ = world.robots[0].pose()
    assert x < 5.0 - world.robots[0].body_radius + 0.01
    assert world.robots[0].tilt() < 0.05


def test_rear_contacts_press_nothing(world):
    park_others(world)
    world.place_robot(0, 4.3, 0.0, math.pi)  # backs into the east wall
    cmd = make_command(world.n_robots)
    cmd.linear[0] = -0.3
    seen = run(world, cmd, 120)
    x, _, _ = world.robots[0].pose()
    assert x > 5.0 - world.robots[0].body_radius - 0.01  # it did reach the wall
    assert not any(seen)


def test_another_robot_ahead_presses_center(world):
    world.place_robot(0, -2.0, 2.0, 0.0)
    world.place_robot(1, -1.3, 2.0, 0.0)
    cmd = make_command(world.n_robots)
    cmd.linear[0] = 0.3
    seen = run(world, cmd, 80)
    assert any(seen)
    assert all(b == (BUMPER_CENTER,) for b in seen if b)


def test_nest_blocks_but_a_homing_robot_touches_it_without_a_bump(world):
    """Searching: the nest is a bump.  Homing: it deposits from where the nest stops it."""
    park_others(world)
    p = world.p
    touch = world.scenario.nest_radius + p.radius  # the controller's touching distance
    cmd = make_command(world.n_robots)
    cmd.linear[0] = 0.3
    for state, bumps in ((SEARCHING, True), (HOMING, False)):
        world.place_robot(0, 1.5, 0.0, math.pi)
        cmd.state[0] = state
        seen = run(world, cmd, 120)
        x, y, _ = world.robots[0].pose()
        assert any(seen) == bumps
        assert math.hypot(x, y) <= touch  # stopped by the nest within the touching distance
        assert math.hypot(x, y) > touch - 0.01


# (c) acoustics -------------------------------------------------------------------------

def broadcast_and_listen(comm):
    w = BulletWorld(small_params(**{"signal.comm": comm}), seed=5)
    try:
        w.place_robot(0, -3.0, 2.0, 0.0)
        w.place_robot(1, 3.0, 2.0, math.pi)
        cmd = make_command(w.n_robots)
        cmd.speaker[0, 0] = True  # robot 0 broadcasts repulsion
        w.step(cmd)
        o = w.observe()
        d = math.hypot(o.x[1] - o.x[0], o.y[1] - o.y[0])
        return o.intensity, d, w.p
    finally:
        w.close()


def test_ideal_comm_reads_eq1():
    intensity, d, p = broadcast_and_listen("ideal")
    assert d == pytest.approx(6.0, abs=1e-4)
    assert intensity[1, 0] == pytest.approx(0.6, abs=1e-4)      # (15 - 6) / 15
    assert intensity[1, 0] == pytest.approx((p.c_max - d) / p.c_max, abs=1e-12)
    assert intensity[0, 0] == 0.0                                 # a robot does not hear itself
    assert intensity[:, 1].tolist() == [0.0, 0.0]                 # no one broadcasts attraction


def test_sound_comm_reads_eq4():
    intensity, d, p = broadcast_and_listen("sound")
    assert intensity[1, 0] == pytest.approx(140.5193 * np.exp(-0.1193 * 6.0) + 48.1824, rel=1e-5)
    assert intensity[0, 0] == 0.0
    assert intensity[:, 1].tolist() == [0.0, 0.0]


def test_static_source_is_heard_and_is_an_obstacle():
    params = load_params(overrides={"world.robots": 1, "world.targets": 0, "world.size": 10.0,
                                    "world.start_mode": "pose", "world.start_x": 1.5,
                                    "world.source_signal": "attraction", "world.source_x": -1.5})
    with BulletWorld(params, seed=0) as w:
        w.place_robot(0, 1.5, 0.0, 0.0)
        w.step(make_command(1))
        o = w.observe()
        assert o.intensity[0, 1] == pytest.approx((15.0 - 3.0) / 15.0, abs=1e-4)
        assert o.intensity[0, 0] == 0.0
        assert len(w.obstacle_ids) == 1
        w.place_robot(0, -1.0, 0.0, math.pi)  # drive into the speaker set-up
        cmd = make_command(1)
        cmd.linear[0] = 0.1
        seen = run(w, cmd, 120)
        assert all(b == (BUMPER_CENTER,) for b in seen if b) and any(seen)
        x, _, _ = w.robots[0].pose()
        assert x - (-1.5) == pytest.approx(0.27 + (w.robots[0].body_radius - 0.177), abs=0.01)


# (d) targets ---------------------------------------------------------------------------

def test_pickup_finish_deposit_keep_conservation_and_the_radius_rules(world):
    park_others(world)
    p = world.p
    tx, ty = world.target_xy[0]
    cmd = make_command(world.n_robots)
    world.check_conservation()

    world.place_robot(0, tx + p.radius + 0.01, ty, 0.0)  # just out of reach
    cmd.pickup[0] = True
    world.step(cmd)
    assert not world.processing[0] and world.on_ground.all()

    world.place_robot(0, tx + p.radius - 0.01, ty, 0.0)  # within reach
    world.step(cmd)
    assert world.processing[0] and not world.on_ground[0] and world.on_ground[1:].all()
    assert world.processed[0] == 0
    world.check_conservation()
    assert world.counts() == {"ground": 3, "processing": 1, "carried": 0, "delivered": 0, "total": 4}
    o = world.observe()
    assert 0 not in o.target_ids[0]  # the processed target is no longer seen
    world.step(cmd)  # a second request while processing is ignored
    assert world.on_ground[1:].all()

    cmd.pickup[0] = False
    cmd.finish_pickup[0] = True
    world.step(cmd)
    assert world.carried[0] == 1 and not world.processing[0]
    world.check_conservation()

    cmd.finish_pickup[0] = False
    cmd.deposit[0] = True
    reach = world.scenario.nest_radius + p.radius
    world.place_robot(0, reach + 0.05, 0.0, math.pi)  # not touching the nest
    world.step(cmd)
    assert world.carried[0] == 1 and world.delivered == 0
    world.place_robot(0, reach, 0.0, math.pi)  # touching it
    world.step(cmd)
    assert world.carried[0] == 0 and world.delivered == 1
    world.check_conservation()
    assert world.counts() == {"ground": 3, "processing": 0, "carried": 0, "delivered": 1, "total": 4}


def test_pickup_takes_the_nearest_target_in_reach(world):
    park_others(world)
    world.target_xy[:2] = [(-2.0, 1.0), (-2.1, 1.0)]
    world.place_robot(0, -2.06, 1.0, 0.0)  # 0.06 m from target 0, 0.04 m from target 1
    assert world.request_pickup(0) == 1
    assert world.request_pickup(0) == -1  # busy processing


def test_visible_targets_are_in_the_robot_frame(world):
    park_others(world)
    world.target_xy[:] = [(-2.0, 2.0), (-2.0, 1.0), (-2.0, -4.5), (4.0, 4.0)]
    world.place_robot(0, -2.0, -1.0, math.pi / 2)  # facing +y
    o = world.observe()
    assert o.target_ids[0].tolist() == [1, 0]  # within V_r = 3 m, nearest first
    np.testing.assert_allclose(o.targets[0], [[2.0, 0.0], [3.0, 0.0]], atol=1e-6)  # straight ahead


def test_the_target_search_of_every_robot_at_once_is_the_per_robot_search():
    """The one-array search gives each robot, bit for bit, what a search of its own gives."""
    p = load_params(overrides={"world.robots": 30, "world.targets": 120, "world.size": 12.0})
    with BulletWorld(p, seed=5) as w:
        rng = np.random.default_rng(2)
        w.target_xy[:] = np.round(rng.uniform(-5, 5, (w.n_targets, 2)), 1)   # ties in distance
        w.on_ground[::7] = False                                             # some taken
        x, y, yaw = (rng.uniform(-5, 5, 30), rng.uniform(-5, 5, 30), rng.uniform(-3, 3, 30))
        x[:3], y[:3] = 30.0, 30.0                                            # seeing nothing
        targets, ids = w._visible_targets(x, y, yaw)
        ground = np.flatnonzero(w.on_ground)
        r2 = p.controller.view_range ** 2
        for i in range(30):
            dx, dy = w.target_xy[ground, 0] - x[i], w.target_xy[ground, 1] - y[i]
            d2 = dx * dx + dy * dy
            order = sorted((j for j in range(len(ground)) if d2[j] <= r2), key=lambda j: (d2[j], j))
            c, s = math.cos(yaw[i]), math.sin(yaw[i])
            expect = [[c * dx[j] + s * dy[j], -s * dx[j] + c * dy[j]] for j in order]
            assert ids[i].tolist() == ground[order].tolist()
            assert targets[i].shape == (len(order), 2)
            assert targets[i].tolist() == expect            # exact, not approximately
        assert sum(len(t) for t in targets) > 30 and not len(targets[0])


# (e) determinism, (f) isolation -------------------------------------------------------

def drive(worlds, steps, seed=11):
    """Step every world with the same random commands; the poses after each step, per world."""
    rng = np.random.default_rng(seed)
    cmds = [make_command(w.n_robots) for w in worlds]
    out = [[] for _ in worlds]
    for _ in range(steps):
        lin = rng.uniform(-0.2, 0.605, size=worlds[0].n_robots)
        ang = rng.uniform(-1.57, 1.57, size=worlds[0].n_robots)
        for w, cmd, poses in zip(worlds, cmds, out):
            cmd.linear[:] = lin
            cmd.angular[:] = ang
            w.step(cmd)
            w.observe()
            poses.append(w.poses())
    return [np.array(p) for p in out]


def test_same_seed_same_poses():
    params = small_params(**{"world.robots": 4, "signal.comm": "noisy_sound"})
    a, b = BulletWorld(params, seed=7), BulletWorld(params, seed=7)
    try:
        (pa,) = drive([a], 120)
        (pb,) = drive([b], 120)
        assert np.array_equal(pa, pb)
        assert np.array_equal(a.observe().intensity, b.observe().intensity)
    finally:
        a.close()
        b.close()


def test_worlds_side_by_side_do_not_interfere():
    params = small_params(**{"world.robots": 4})
    alone = BulletWorld(params, seed=2)
    (p_alone,) = drive([alone], 80)
    alone.close()
    b = BulletWorld(params, seed=2)
    c = BulletWorld(small_params(**{"world.robots": 4, "world.size": 12.0}), seed=9)
    try:
        assert b.client._client != c.client._client
        p_b, p_c = drive([b, c], 80)  # interleaved, step by step
        assert np.array_equal(p_b, p_alone)
        assert not np.array_equal(p_c, p_b)
    finally:
        b.close()
        c.close()


# closed loop ---------------------------------------------------------------------------

def fill_policy_observation(o, obs):
    """Fill a policy Observation from a BulletObservation, the way controller_node reads its topics."""
    obs.x[:], obs.y[:], obs.heading[:] = o.x, o.y, o.yaw
    obs.intensity[:] = o.intensity
    for i in range(len(o.x)):
        obs.bumped[i] = bool(o.bumpers[i])
        obs.bump_normal[i] = bump_normal(o.bumpers[i][0], o.yaw[i]) if o.bumpers[i] else 0.0
        obs.n_seen[i] = len(o.targets[i])
        if len(o.targets[i]):  # nearest first
            obs.target_x[i], obs.target_y[i] = to_odom(o.x[i], o.y[i], o.yaw[i], *o.targets[i][0])
    obs.carried[:] = o.carried
    obs.processing[:] = o.processing


def test_velocity_smoother_limits_the_linear_acceleration(world):
    park_others(world)
    world.place_robot(0, -2.0, -1.0, 0.0)
    cmd = make_command(world.n_robots)
    cmd.linear[0] = 0.605
    step = world.params.bullet.accel_limit * world.p.dt    # 3 m/s^2 / 40 Hz = 0.075 m/s
    speeds = []
    for _ in range(10):
        world.step(cmd)
        speeds.append(world.robots[0].linear)
    assert speeds == pytest.approx([k * step for k in range(1, 9)] + [0.605, 0.605])
    cmd.linear[0] = 0.0
    world.step(cmd)
    assert world.robots[0].linear == pytest.approx(0.605 - step)


def test_rotate_then_drive_gait_settles(world):
    # the policy's gait (rotate dead-beat at up to 1.57 rad/s while the heading error
    # exceeds 0.01 rad, else drive at full speed): without the smoother the yaw ran on
    # ~0.04 rad at every switch to driving and the robot chattered for ever
    park_others(world)
    world.place_robot(0, -2.0, -1.0, 0.0)
    goal, tol, dt = 2.0, world.p.heading_tolerance, world.p.dt
    cmd = make_command(world.n_robots)
    modes = []
    for _ in range(120):
        err = (goal - world.robots[0].pose()[2] + math.pi) % (2 * math.pi) - math.pi
        rotate = abs(err) > tol
        cmd.angular[0] = max(-1.57, min(1.57, err / dt)) if rotate else 0.0
        cmd.linear[0] = 0.0 if rotate else 0.605
        modes.append(rotate)
        world.step(cmd)
    switches = sum(a != b for a, b in zip(modes, modes[1:]))
    assert sum(modes) <= 2.0 / (1.57 * dt) + 12      # 51 steps for the rotation itself
    assert switches <= 7 and not any(modes[-40:])    # settled: driving straight at the end
    x, y, h = world.robots[0].pose()
    assert abs(h - goal) < 0.02
    assert math.hypot(x + 2.0, y + 1.0) > 0.605 * 40 * dt * 0.9


def test_rep_att_controller_forages_in_the_bullet_world():
    params = small_params(**{"world.robots": 4, "world.targets": 12, "controller.capacity": 2,
                             "controller.processing_time": 0.5})
    with BulletWorld(params, seed=4) as w:
        p, n = w.p, w.n_robots
        state, obs, cmd = make_controller_state(n, p.queue), make_observation(n), make_command(n)
        rng = np.random.default_rng(99)
        for _ in range(int(round(40.0 / p.dt))):
            fill_policy_observation(w.observe(), obs)
            controller_step(state, obs, cmd, p, rng)
            w.step(cmd)
            w.check_conservation()
        assert w.delivered >= 1
        assert max(r.tilt() for r in w.robots) < 0.05
        xy = w.poses()[:, :2]
        assert np.all(np.abs(xy) < w.scenario.half_x - 0.17)
