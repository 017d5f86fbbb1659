# One real Turtlebot2 (Kobuki base + omnidirectional microphone), SPEC section 7 and
# experiment 5: the 5 m x 3 m arena exists only in odometry (virtual walls), the
# white-noise source at (-1.5, 0) m is a real speaker (the robot bumps into it).
# One file for every node of the run; pass it to each with
#   --ros-args --params-file config/turtlebot2_real.yaml
# The "/**/" keys match the node whatever its namespace (the Kobuki driver runs in /,
# the other three in /robot_0).  See docs/real_robot.md, "On a real Turtlebot2".

# The Kobuki driver (package kobuki_node, executable kobuki_ros_node, started with
# -r __node:=kobuki so that this key matches).
/**/kobuki:
  ros__parameters:
    device_port: /dev/ttyUSB0   # /dev/kobuki with the Kobuki udev rule
    cmd_vel_timeout_sec: 0.6    # the driver stops the wheels without commands for this long
    publish_tf: true
    use_imu_heading: true       # heading from the gyro: the virtual walls rely on it

/**/kobuki_bridge:
  ros__parameters:
    controller_cmd_vel: cmd_vel
    kobuki_velocity: /commands/velocity
    kobuki_bumper: /events/bumper
    controller_bumper: bumper
    kobuki_odom: /odom
    controller_odom: odom
    odom_rate: 40.0             # Hz = robot.control_rate: the Kobuki's ~50 Hz odometry resampled,
                                # so that one controller step is one 0.025 s period

# The microphone driver (mic_driver_node; every key in config/mic_driver_node.yaml).
/**/mic_driver_node:
  ros__parameters:
    source: device              # capture with sounddevice (PortAudio)
    device: ""                  # input name (substring) or index; "" = the system default
    sample_rate: 48000          # Hz
    block_size: 0               # frames per audio callback; 0 = PortAudio's choice
    channels: 1
    period: 0.0                 # s per reading; 0 = 1 / robot.control_rate (1/40 s)
    gain: 1.0                   # intensity = gain * RMS; calibrate: gain = signal.ambient / room RMS
    repulsion_hz: 1000.0        # band centres and full widths, Hz: the speakers' two signal types
    repulsion_width_hz: 400.0
    attraction_hz: 3000.0       # white noise fills every band; experiment 5 listens to this one only
    attraction_width_hz: 400.0

/**/controller_node:
  ros__parameters:
    robot_id: 0
    seed: 0                     # change per repetition
    watchdog_timeout: 0.5       # s without odometry -> zero cmd_vel
    lockstep: false             # real time: one step per odometry message
    nest_x: 0.0                 # m, odom (no targets, so no homing in experiment 5)
    nest_y: 0.0
    virtual_walls: true
    virtual_walls_center_x: 0.0 # m: start the driver (or reset its odometry) at the arena centre,
    virtual_walls_center_y: 0.0 #    facing +x (away from the source)
    virtual_walls_size_x: 5.0   # m
    virtual_walls_size_y: 3.0   # m
    robot:
      speed: 0.1                # m/s, the single-robot experiment
      control_rate: 40.0        # Hz
    controller:
      variant: selective_attraction   # "Rep-Att" of experiment 5 (attraction only); random_walk for the baseline
    signal:
      comm: noisy_sound
      queue: 40
    world:
      nest_radius: 0.0          # no nest in the arena
