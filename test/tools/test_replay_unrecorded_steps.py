"""``repatt-replay check`` of a free-running log names the controller steps the log does not hold.

Found (issue 33): a ``repatt-turtlebot2 --sim`` rehearsal checked with ``--no-lockstep``
"diverged" at step 12: the controller's ``/diagnostics`` counted 115 steps at t = 3 s
while the log held 36 odometry messages: the recorder had joined 79 steps late, so the
controller's random draws were ahead of any re-execution from the log's start.
"""
from types import SimpleNamespace

from helpers import encode_odometry
from repatt_ros.ros.wire import protocol
from repatt_ros.tools.replay.checking import controller_for, RobotCheck


def _diag(name: str, steps: str):
    kv = [SimpleNamespace(key="step_rate_hz", value="40"), SimpleNamespace(key="steps", value=steps)]
    return SimpleNamespace(status=[SimpleNamespace(name="/robot_1/controller_node", values=[]),
                                   SimpleNamespace(name=name, values=kv)])


def _checked(n_odom: int) -> RobotCheck:
    ctrl, _ = controller_for(None, 0, seed=1)
    rc = RobotCheck(0, ctrl, lockstep=False)
    for k in range(n_odom):
        t = 0.025 * k
        rc.feed("odom", int(t * 1e9), encode_odometry(0.01 * k, 0.0, 0.0, (0.4, 0.0, 0.0), protocol.stamp(t)))
    return rc


def test_a_controller_ahead_of_the_log_is_named_with_its_missing_steps():
    rc = _checked(36)
    rc.diagnostics(_diag("/robot_0/controller_node", "115"))
    rc.diagnostics(_diag("/robot_0/controller_node", "500"))      # only the first status counts
    assert rc.result()["unrecorded_steps"] == 79


def test_a_log_that_holds_every_step_has_none_missing():
    rc = _checked(36)
    rc.diagnostics(_diag("/robot_0/controller_node", "37"))       # one step in flight: not missing
    assert rc.result()["unrecorded_steps"] == 0
    other = _checked(10)
    other.diagnostics(_diag("/robot_7/controller_node", "90"))    # another robot's status
    assert other.result()["unrecorded_steps"] == 0
