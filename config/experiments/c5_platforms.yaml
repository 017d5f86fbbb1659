name: c5_platforms
description: >
  Claim C5 on both platforms where the fast engine contradicts it: four clusters and
  uniform, 50 m, realistic sound (SPEC 6.3, the settings of exp3_realistic_sound):
  noisy Rep-Att (Q = 40) against Random Walk, on the fast engine and on the ROS 2 +
  pybullet stack (repatt-swarm, lockstep, composed), 10 repetitions each.
repetitions: 10
base_seed: 1153
time_cap: 5000
base: {world.size: 50}
axes:
  platform: [engine, ros]
  distribution: [four_clusters, uniform]
  algorithm:
    random_walk: {controller.variant: random_walk, signal.comm: sound}
    rep_att_noisy_q40: {controller.variant: rep_att, signal.comm: noisy_sound, signal.queue: 40}
reference: random_walk
compare: [[rep_att_noisy_q40, random_walk]]
