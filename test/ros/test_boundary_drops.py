"""Bad values from the outside at the Kobuki bridge and the microphone driver: dropped and counted.

Real publish / subscribe on loopback (own ROS_DOMAIN_ID, see conftest).
"""

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import UInt8MultiArray

from helpers import N, RATE, SpinThread, tone, wait_until
from repatt_ros.core import mic_analysis as ma
from repatt_ros.ros import kobuki_bridge as kb
from repatt_ros.ros import mic_driver_node as mdn
from repatt_ros.ros.diagnostics import dropped_of, values_of
from repatt_ros.ros.wire import topics

NAN = float("nan")


def odom(x):
    m = Odometry()
    m.pose.pose.position.x = x
    m.pose.pose.orientation.w = 1.0
    return m


def test_kobuki_bridge_drops_bad_odometry_and_bumper_codes_and_reports_them(ros):
    node = kb.KobukiBridge(namespace="/robot_2", bumper_type=UInt8MultiArray,
                           bumper_fields=lambda m: (m.data[0], m.data[1]))
    peer = rclpy.create_node("drops_peer", namespace="/robot_2")
    bumper_pub = peer.create_publisher(UInt8MultiArray, "/events/bumper", 10)
    odom_pub = peer.create_publisher(Odometry, "/odom", 10)
    got_odom, got_bumper, statuses = [], [], []
    peer.create_subscription(Odometry, topics.ODOM, lambda m: got_odom.append(m.pose.pose.position.x), 10)
    peer.create_subscription(UInt8MultiArray, topics.BUMPER, lambda m: got_bumper.append(list(m.data)), 10)
    peer.create_subscription(DiagnosticArray, topics.DIAGNOSTICS_TOPIC, lambda m: statuses.extend(
        s for s in m.status if s.name == "/robot_2/kobuki_bridge"), 10)
    spin = SpinThread(SingleThreadedExecutor(), (node, peer))
    try:
        wait_until(lambda: bumper_pub.get_subscription_count() > 0 and odom_pub.get_subscription_count() > 0
                   and all(s.get_publisher_count() > 0 for s in peer.subscriptions)
                   and node.odom_pub.get_subscription_count() > 0
                   and node.bumper_pub.get_subscription_count() > 0,
                   what="discovery (both directions)")
        for x in (1.0, NAN, 2.0):
            odom_pub.publish(odom(x))
        for data in ([0, 1], [7, 1], [2, 0]):
            bumper_pub.publish(UInt8MultiArray(data=data))
        wait_until(lambda: got_odom == [1.0, 2.0] and got_bumper == [[0, 1], [2, 0]], what="forwarding")
        assert node.drops.as_dict() == {"kobuki_bumper": 1, "kobuki_odom": 1}
        wait_until(lambda: statuses and values_of(statuses[-1])["dropped_total"] == "2",
                   what="a status with both drops")
        assert statuses[-1].hardware_id == "robot_2"
        assert dropped_of(statuses[-1]) == {"kobuki_bumper": 1, "kobuki_odom": 1}
    finally:
        spin.close()
        node.destroy_node()
        peer.destroy_node()


def test_mic_driver_drops_a_non_finite_reading(ros, tmp_path):
    # 6 periods of a 1000 Hz tone as float32, one NaN sample in period 2: 5 readings published
    x = tone(1000, 0.3, 6 * N)
    x[2 * N + 17] = NAN
    path = tmp_path / "nan.wav"
    ma.write_wav(path, x, RATE, dtype="float32")
    node = mdn.MicDriverNode(parameter_overrides=[
        Parameter(k, value=v) for k, v in {"source": "file", "file": str(path), "rate": 0.0}.items()])
    try:
        rclpy.spin_until_future_complete(node, node.done, timeout_sec=60.0)
        assert node.done.done() and node.n_periods == 6
        assert node.published == 5 and node.drops.as_dict() == {mdn.MIC_INTENSITY: 1}
        assert np.isfinite(node.last.intensity)
    finally:
        node.destroy_node()
