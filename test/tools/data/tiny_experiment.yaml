name: tiny
description: A few small runs for the runner's tests.
repetitions: 3
base_seed: 77
time_cap: 200
base: {world.robots: 4, world.targets: 12, world.size: 12.0, world.distribution: two_clusters}
axes:
  algorithm:
    random_walk: {controller.variant: random_walk}
    rep_att: {controller.variant: rep_att}
  q: {q1: {signal.queue: 1}, q5: {signal.queue: 5}}
reference: random_walk
compare: [[rep_att, random_walk]]
