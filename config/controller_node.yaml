# Defaults of the controller node's own parameters (ROS 2 parameter file layout).
# The Rep-Att parameters themselves (controller.*, signal.*, robot.*, world.nest_radius)
# are declared by the node with the values of config/params.yaml, then params_file (this
# file lists only the node's own parameters: an extra key is refused); set them with
# --ros-args -p controller.variant:=random_walk or a parameter file (--params-file).
# The comment after a key is its ROS parameter description (ros2 param describe); the
# allowed values are the node's table in repatt_ros/ros/node_params.py.
controller_node:
  ros__parameters:
    robot_id: 0              # the robot's index (namespace /robot_<id>), also mixed into its seed
    seed: 0                  # random draws of this robot's controller
    watchdog_timeout: 0.5    # s without odometry before cmd_vel is set to zero
    nest_x: 0.0              # m, the nest in the odom frame (x)
    nest_y: 0.0              # m, the nest in the odom frame (y)
    lockstep: false          # true: step once per full set of inputs (mic/*, bumper, targets, carried,
                             # processing, odom: one each), the world node's lockstep; false: per odom
    wait_for_subscribers: 0  # free-running: subscribe to the inputs only once every output (cmd_vel ...)
                             # has this many subscribers (a rehearsal: 2, the world and the recorder)
    frame_prefix: ""         # frames of this robot: "" keeps the driver's odom / base_link (one real
                             # robot); repatt-swarm sets robot_<i>/ (robot_<i>/odom, robot_<i>/base_link)
    params_file: ""          # a params file (config/params.yaml layout, every key or some) over
                             # config/params.yaml, under the -p values: the run's (repatt-swarm
                             # --processes, repatt-turtlebot2) or e.g. repatt-fit-sound's sound model
    virtual_walls: false     # true: the rectangle below (odom frame) acts as walls that bump the robot
                             # (SPEC experiment 5, a real robot in a 5 m x 3 m arena)
    virtual_walls_center_x: 0.0   # m, centre of the virtual arena in odom (x)
    virtual_walls_center_y: 0.0   # m, centre of the virtual arena in odom (y)
    virtual_walls_size_x: 5.0     # m, full extent along x; must be > 2 * robot.radius
    virtual_walls_size_y: 3.0     # m, full extent along y; must be > 2 * robot.radius
