"""The Rep-Att controller core: parameters, variants, signals, gradient filter, policy.

Pure Python/numpy (compiled by numba where available).  Nothing here imports rclpy,
pybullet, matplotlib or :mod:`sim_world`; the fast engine, the pybullet world, the ROS
nodes and the tools all sit on top of it.
"""
