name: exp3_realistic_sound
description: >
  SPEC 6.3. Realistic sound in the 50 m world: five distributions; Random Walk,
  noiseless Rep-Att (Q = 1) and noisy Rep-Att (Q = 40).
repetitions: 30
base_seed: 1003
time_cap: 5000
base: {world.size: 50}
axes:
  distribution: [one_cluster, two_clusters, four_clusters, uniform, half_cluster]
  algorithm:
    random_walk: {controller.variant: random_walk, signal.comm: sound}
    rep_att_noiseless: {controller.variant: rep_att, signal.comm: sound, signal.queue: 1}
    rep_att_noisy_q40: {controller.variant: rep_att, signal.comm: noisy_sound, signal.queue: 40}
reference: random_walk
compare: [[rep_att_noisy_q40, random_walk], [rep_att_noiseless, random_walk]]
