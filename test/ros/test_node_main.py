"""node_main.run_node: a node stopped by a signal exits quietly (issue 33; own ROS_DOMAIN_ID, see conftest).

rclpy's signal handler (SIGINT, SIGTERM) shuts the context down from its own thread, so a
timer callback that is publishing at that moment raises RCLError ("publisher's context is
invalid"); about once in 9 stops world_node printed that traceback.  Here the shutdown is
made to happen exactly there: the node's ``spin`` shuts the context down and then publishes,
as the timer would, so the test does not depend on when a signal lands.
"""
import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("pybullet")
from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import Int32  # noqa: E402

from repatt_ros.ros.node_main import run_node  # noqa: E402
from repatt_ros.ros.world_node import WorldNode  # noqa: E402


def _make_publisher_node():
    node = rclpy.create_node("node_main_test")
    node.pub = node.create_publisher(Int32, "/node_main_test", 10)
    return node


def test_a_publish_after_the_shutdown_is_the_shutdown_not_a_traceback(capsys):
    raised = []

    def spin(node):
        rclpy.shutdown()                       # what the signal handler does meanwhile
        try:
            node.pub.publish(Int32(data=1))
        except Exception as exc:  # noqa: BLE001 - recorded, then raised on as rclpy does
            raised.append(exc)
            raise

    assert run_node("test_node", _make_publisher_node, [], spin=spin) == 0
    assert raised and "context is invalid" in str(raised[0])     # the real error was raised ...
    captured = capsys.readouterr()
    assert captured.err == "" and captured.out == ""             # ... and ended the node quietly


def test_the_world_nodes_observation_published_after_the_shutdown_exits_0_quietly(capsys):
    def make():
        return WorldNode(parameter_overrides=[Parameter("robots", value=1), Parameter("targets", value=0),
                                              Parameter("world_size", value=10.0),
                                              Parameter("lockstep", value=False)])

    def spin(node):
        rclpy.shutdown()
        node._publish_observation()            # what its timer does at each step

    assert run_node("world_node", make, [], spin=spin) == 0
    assert "Traceback" not in capsys.readouterr().err


def test_an_error_while_the_context_is_valid_is_still_raised():
    def spin(node):
        raise RuntimeError("a real bug")

    with pytest.raises(RuntimeError, match="a real bug"):
        run_node("test_node", _make_publisher_node, [], spin=spin)
    assert not rclpy.ok()                      # and the context was shut down all the same
