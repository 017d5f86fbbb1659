# Defaults of the kobuki_bridge node (ROS 2 parameter file layout): it maps the real
# Kobuki driver's topics (kobuki_node, namespace / by default) to the controller's
# (relative names: run the bridge in the robot's namespace, e.g. -r __ns:=/robot_0).
# Topic names are fixed at start-up; an input and its output must not resolve to
# the same topic.
# The comment after a key is its ROS parameter description (ros2 param describe); the
# allowed values are the node's table in repatt_ros/ros/node_params.py.
kobuki_bridge:
  ros__parameters:
    controller_cmd_vel: cmd_vel            # in:  controller_node's geometry_msgs/Twist
    kobuki_velocity: /commands/velocity    # out: the Kobuki driver's velocity command (Twist)
    kobuki_bumper: /events/bumper          # in:  kobuki_ros_interfaces/msg/BumperEvent
    controller_bumper: bumper              # out: std_msgs/UInt8MultiArray [bumper, state]
    kobuki_odom: /odom                     # in:  the Kobuki driver's nav_msgs/Odometry (~50 Hz)
    controller_odom: odom                  # out: nav_msgs/Odometry, one control step per message
    odom_rate: 0.0           # Hz; 0 forwards every odometry message as it comes; > 0 forwards the
                             # latest new one on a timer at this rate (e.g. 40.0 = robot.control_rate)
