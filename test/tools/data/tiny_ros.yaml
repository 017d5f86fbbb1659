name: tiny_ros
description: Four small runs on the ROS 2 stack for the platform tests.
platform: ros
repetitions: 2
base_seed: 91
time_cap: 120
base: {world.robots: 2, world.targets: 4, world.size: 6.0, world.distribution: two_clusters}
axes:
  algorithm:
    random_walk: {controller.variant: random_walk}
    rep_att: {controller.variant: rep_att}
reference: random_walk
compare: [[rep_att, random_walk]]
