"""The ROS 2 layer: one node per file, the topic protocol and the node entry points.

Built on :mod:`repatt_ros.core` (the controller) and, for the world node, on
:mod:`sim_world.bullet` (the pybullet world).
"""
