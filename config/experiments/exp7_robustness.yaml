name: exp7_robustness
description: >
  Robustness (issue 12): is a verdict the one fixed layout draw, or the start? The
  exp 1 (idealised) and exp 3 (realistic sound) cells that claims C1, C2 and C5 rest
  on, for uniform, half_cluster and four_clusters, under each set-up: the committed
  layout with the start rings (as exp 1 and exp 3), a layout redrawn every
  repetition, five other fixed layout seeds, and a random start (uniform in the
  annulus 0.8-4 m around the nest, no overlaps, random headings) on the committed
  layout. Random Walk hears nothing, so one Random Walk cell is the reference of both.
repetitions: 30
base_seed: 1007
time_cap: 5000
base: {world.size: 50}
axes:
  distribution: [uniform, half_cluster, four_clusters]
  algorithm:
    random_walk: {controller.variant: random_walk, signal.comm: ideal}
    repeller: {controller.variant: repeller, signal.comm: ideal}
    selective_repulsion: {controller.variant: selective_repulsion, signal.comm: ideal}
    selective_attraction: {controller.variant: selective_attraction, signal.comm: ideal}
    rep_att: {controller.variant: rep_att, signal.comm: ideal}
    rep_att_noiseless: {controller.variant: rep_att, signal.comm: sound, signal.queue: 1}
    rep_att_noisy_q40: {controller.variant: rep_att, signal.comm: noisy_sound, signal.queue: 40}
  setup:
    fixed_rings: {}
    redrawn: {world.redraw_layout: true}
    layout_seed_1: {world.layout_seed: 1}
    layout_seed_2: {world.layout_seed: 2}
    layout_seed_3: {world.layout_seed: 3}
    layout_seed_4: {world.layout_seed: 4}
    layout_seed_5: {world.layout_seed: 5}
    annulus_start: {world.start_mode: annulus, world.start_inner_radius: 0.8, world.start_outer_radius: 4.0}
reference: random_walk
compare: [[rep_att, random_walk], [rep_att, repeller], [rep_att, selective_attraction],
          [rep_att, selective_repulsion], [rep_att_noisy_q40, random_walk],
          [rep_att_noisy_q40, rep_att_noiseless]]
common_seeds_over: [setup]   # every set-up runs on the same robot seeds: differences are the set-up's
