# A layout from a plugin file, swept over its own parameter (docs/extending.md):
# targets on a ring around the nest (examples/plugins/ring.py), Rep-Att against Random Walk.
#   repatt-experiments run examples/experiments/ring_layout.yaml --out reports/ext_ring_layout
#   repatt-experiments report examples/experiments/ring_layout.yaml --out reports/ext_ring_layout
name: ring_layout
description: Rep-Att and Random Walk with the 200 targets on a ring of radius 8 or 16 m around the nest
plugins: [../plugins/ring.py]          # relative to this file; recorded with every row
repetitions: 30
base_seed: 2902
time_cap: 3000
base:
  world.distribution: ring
  signal.comm: ideal
axes:
  ring.radius: [8, 16]
  algorithm:
    random_walk: {controller.variant: random_walk}
    rep_att: {controller.variant: rep_att}
reference: random_walk
