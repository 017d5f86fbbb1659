name: wall_obstacles
description: >
  Arenas with walls (issue 31): the paper's setting (two clusters 17 m from the nest, 36
  robots, 200 targets, a 50 m world, idealised signals) in the open arena and with a
  12 m wall, 0.2 m thick, 10 m from the nest across the way to the cluster at bearing 0
  (config/scenarios/wall.yaml), for Rep-Att and Random Walk under both homing choices:
  the paper's straight homing (a bump avoided as in any state, then straight at the nest
  again) and following the obstacle round (controller.homing_avoidance: follow, a
  Bug-style rule on bumpers, odometry and the nest bearing). The wall blocks neither
  sight nor sound. Censored runs (short of T90 at the 3000 s cap) are counted, and the
  pairs with censored runs are compared by the log-rank test and Kaplan-Meier restricted
  means.
repetitions: 30
base_seed: 3101
time_cap: 3000
base: {world.size: 50, world.distribution: two_clusters, signal.comm: ideal}
axes:
  arena:
    open: {}
    wall: {world.obstacles: [{segment: [10.0, -6.0, 10.0, 6.0], thickness: 0.2}]}
  algorithm:
    random_walk: {controller.variant: random_walk, controller.homing_avoidance: straight}
    random_walk_follow: {controller.variant: random_walk, controller.homing_avoidance: follow}
    rep_att: {controller.variant: rep_att, controller.homing_avoidance: straight}
    rep_att_follow: {controller.variant: rep_att, controller.homing_avoidance: follow}
reference: random_walk
compare: [[rep_att, random_walk], [rep_att_follow, random_walk_follow], [rep_att_follow, rep_att],
          [random_walk_follow, random_walk]]
common_seeds_over: [arena, algorithm]   # every cell runs on the same robot seeds
