"""Shared fixtures; every process the tests start keeps DDS on loopback."""
import os

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from repatt_ros.params import load_params  # noqa: E402


@pytest.fixture(scope="session")
def defaults():
    return load_params()


def small(**overrides):
    """Params of a small quick world (8 robots, 40 targets, 20 m), plus overrides."""
    base = {"world.robots": 8, "world.targets": 40, "world.size": 20.0}
    base.update({k.replace("__", "."): v for k, v in overrides.items()})
    return load_params(overrides=base)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope="module")
def ros():
    """rclpy initialised for one test module (ROS tests: real pub/sub on loopback)."""
    rclpy = pytest.importorskip("rclpy")
    rclpy.init()
    yield
    rclpy.shutdown()


def wait_until(cond, timeout=5.0, what=None):
    """Poll ``cond()`` every 5 ms until it is true; AssertionError after ``timeout`` s of wall time."""
    import time
    end = time.time() + timeout
    while time.time() < end:
        if cond():
            return True
        time.sleep(0.005)
    raise AssertionError(f"timed out waiting for {what or 'the condition on line %d' % cond.__code__.co_firstlineno}")
