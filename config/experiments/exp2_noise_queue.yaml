name: exp2_noise_queue
description: >
  SPEC 6.2. Two clusters: Random Walk, noiseless Rep-Att (sound model, Q = 1) and
  Rep-Att with the noisy sound model for queue sizes Q from 1 to 80.
repetitions: 30
base_seed: 1002
time_cap: 5000
base: {world.distribution: two_clusters, world.size: 50}
axes:
  algorithm:
    random_walk: {controller.variant: random_walk, signal.comm: sound}
    rep_att_noiseless: {controller.variant: rep_att, signal.comm: sound, signal.queue: 1}
    q1: {controller.variant: rep_att, signal.comm: noisy_sound, signal.queue: 1}
    q5: {controller.variant: rep_att, signal.comm: noisy_sound, signal.queue: 5}
    q10: {controller.variant: rep_att, signal.comm: noisy_sound, signal.queue: 10}
    q20: {controller.variant: rep_att, signal.comm: noisy_sound, signal.queue: 20}
    q40: {controller.variant: rep_att, signal.comm: noisy_sound, signal.queue: 40}
    q60: {controller.variant: rep_att, signal.comm: noisy_sound, signal.queue: 60}
    q80: {controller.variant: rep_att, signal.comm: noisy_sound, signal.queue: 80}
reference: random_walk
figure: queue
compare: [[q40, random_walk], [q1, random_walk], [q40, rep_att_noiseless]]
