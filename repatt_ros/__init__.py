"""repatt_ros: the Rep-Att swarm-foraging controller.

Layers, bottom up: :mod:`repatt_ros.core` (the controller, pure Python/numpy, imports
neither rclpy nor pybullet), then :mod:`sim_world` (the worlds, on the core only), then
:mod:`repatt_ros.ros` (one ROS 2 node per file) and :mod:`repatt_ros.tools`
(command-line tools).
"""
__version__ = "0.1.0"
