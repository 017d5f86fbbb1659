name: exp1_idealised
description: >
  SPEC 6.1. Idealised (linear) communication in the 50 m world: the five
  distributions x the five variants, the Global Detector and Idealized Foraging.
repetitions: 30
base_seed: 1001
time_cap: 5000
base: {signal.comm: ideal, world.size: 50}
axes:
  distribution: [one_cluster, two_clusters, four_clusters, uniform, half_cluster]
  algorithm:
    random_walk: {controller.variant: random_walk}
    repeller: {controller.variant: repeller}
    selective_repulsion: {controller.variant: selective_repulsion}
    selective_attraction: {controller.variant: selective_attraction}
    rep_att: {controller.variant: rep_att}
    global_detector: {controller.variant: global_detector}
reference: random_walk
idealized: true
compare: [[rep_att, random_walk], [rep_att, repeller]]
