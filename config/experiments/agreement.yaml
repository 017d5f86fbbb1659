name: agreement
description: >
  Do the fast engine and the ROS 2 + pybullet stack agree? The same reduced scenario on
  both platforms (the platform axis): 8 robots, 40 targets, a 20 m arena, two clusters
  (the committed layout scaled down), Rep-Att, idealised communication, until half the
  targets are home (T50), cap 1500 s; every other parameter the config/params.yaml
  default. The ROS runs are repatt-swarm (the world node and 8 lockstep controller
  nodes composed in one process, loopback, a domain id of their own). The platforms
  draw from independent random streams, so the runs are compared as distributions
  (Mann-Whitney U, Kolmogorov-Smirnov), not run by run.
report: distributions
repetitions: 40
base_seed: 1101
time_cap: 1500
base:
  world.robots: 8
  world.targets: 40
  world.size: 20.0
  world.distribution: two_clusters
  controller.variant: rep_att
  signal.comm: ideal
  signal.queue: 1
  run.goal_fraction: 0.5
axes:
  platform: [engine, ros]
compare: [[engine, ros]]
