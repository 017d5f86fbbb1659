"""repatt_ros: the Rep-Att swarm-foraging controller (core, ROS 2 nodes, tools).

The controller core (:mod:`repatt_ros.params`, :mod:`repatt_ros.signals`,
:mod:`repatt_ros.gradient_filter`, :mod:`repatt_ros.policy`) imports neither
rclpy nor pybullet.
"""
__version__ = "0.1.0"
