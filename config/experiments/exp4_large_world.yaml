name: exp4_large_world
description: >
  SPEC 6.4. Experiment 3 in the 100 m x 100 m world (same target positions): five distributions; Random Walk,
  noiseless Rep-Att (Q = 1) and noisy Rep-Att (Q = 40).
repetitions: 30
base_seed: 1004
time_cap: 5000
base: {world.size: 100}
axes:
  distribution: [one_cluster, two_clusters, four_clusters, uniform, half_cluster]
  algorithm:
    random_walk: {controller.variant: random_walk, signal.comm: sound}
    rep_att_noiseless: {controller.variant: rep_att, signal.comm: sound, signal.queue: 1}
    rep_att_noisy_q40: {controller.variant: rep_att, signal.comm: noisy_sound, signal.queue: 40}
reference: random_walk
compare: [[rep_att_noisy_q40, random_walk], [rep_att_noiseless, random_walk]]
