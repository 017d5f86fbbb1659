"""repatt_ros: the Rep-Att swarm-foraging controller.

Layers, bottom up: :mod:`repatt_ros.core` (the controller, pure Python/numpy, imports
neither rclpy nor pybullet) and :mod:`repatt_ros.common` (the shared helpers: argument
parser, child processes), then :mod:`sim_world` (the worlds on the core and
``common``; the experiment runner, CLIs and snapshots beside them, none of them on
rclpy or the tools), then :mod:`repatt_ros.ros` (one ROS 2 node per file, on the core,
``common`` and the pybullet world; no tool) and :mod:`repatt_ros.tools` (command-line
tools). See the README's layout and test/core/test_layering.py.
"""
__version__ = "0.1.0"
