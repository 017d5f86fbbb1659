# Defaults of the world node's own parameters (ROS 2 parameter file layout).
# The world runs on config/params.yaml, then params_file (below); its shape (robots,
# targets, world_size, distribution, variant, comm, queue, seed: world.robots,
# world.targets, world.size, world.distribution, controller.variant, signal.comm,
# signal.queue, run.seed, named as repatt-swarm's flags) is declared by the node with
# those values; override them here or with --ros-args -p robots:=8.
# The comment after a key is its ROS parameter description (ros2 param describe); the
# allowed values are the node's table in repatt_ros/ros/node_params.py.
world_node:
  ros__parameters:
    lockstep: true           # step k+1 only once every robot sent its step-k commands (count barrier)
    step_timeout: 5.0        # s of wall time before the laggards of a step are logged
    fail_on_timeout: false   # true: stop (raise) at the first step_timeout instead of waiting on
    connect_timeout: 60.0    # s of wall time without a new controller connection (counted from the last
                             # new one) before a lockstep world that misses some exits 1 naming them
    realtime: false          # true: pace the steps to the wall clock at robot.control_rate (40 Hz)
    cmd_vel_timeout: 0.5     # s of sim time a free-running world drives a robot on its last cmd_vel before
                             # stopping its wheels (a dead controller); 0: no watchdog
    max_steps: 0             # stop after this many steps; 0: no limit
    wait_for_subscribers: 0  # subscribers every robot output topic (odom ...) needs before step 0, the
                             # world topics one fewer (free-running: the clock stays at 0 meanwhile);
                             # 0: one (two with a recorder of repatt-swarm)
    markers_period: 0.25     # s of sim time between /world/markers (MarkerArray for Foxglove; built only
                             # while something subscribes); 0: none
    params_file: ""          # a params file (config/params.yaml layout, every key or some) over
                             # config/params.yaml: the run's (repatt-swarm, repatt-turtlebot2) or
                             # e.g. the sound model written by repatt-fit-sound
