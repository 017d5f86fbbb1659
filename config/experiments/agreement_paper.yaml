name: agreement_paper
description: >
  The paper scenario on both platforms (the platform axis): 36 robots, 200 targets, a
  50 m arena, two clusters, Rep-Att, idealised communication, to T90, cap 3000 s.
  Compared as distributions (Mann-Whitney U, Kolmogorov-Smirnov).
report: distributions
repetitions: 20
base_seed: 1102
time_cap: 3000
base:
  world.robots: 36
  world.targets: 200
  world.size: 50.0
  world.distribution: two_clusters
  controller.variant: rep_att
  signal.comm: ideal
  signal.queue: 1
  run.goal_fraction: 0.9
axes:
  platform: [engine, ros]
compare: [[engine, ros]]
