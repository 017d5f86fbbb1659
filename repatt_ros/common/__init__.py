"""The bottom layer's shared helpers: what the worlds, the ROS layer and the tools all use.

* :mod:`repatt_ros.common.cli`: the argument parser of every command (one-line errors,
  exit status 2);
* :mod:`repatt_ros.common.processes`: child processes that die with their parent;
* :mod:`repatt_ros.common.messages`: a ROS message class by its type name.

Nothing here imports rclpy, pybullet, ``sim_world`` or a higher layer of ``repatt_ros``
at module level (test/core/test_layering.py), so ``sim_world`` and ``repatt_ros.ros``
may import it.
"""
