# A sweep the paper did not run, with a variant from a plugin file (docs/extending.md):
# Rep-Att against the memory variant of examples/plugins/memory.py, two layouts.
#   repatt-experiments run examples/experiments/memory_vs_rep_att.yaml --out runs/memory
#   repatt-experiments report examples/experiments/memory_vs_rep_att.yaml --out runs/memory
name: memory_vs_rep_att
description: Rep-Att and the memory variant (back to the last pick-up site after each deposit)
plugins: [../plugins/memory.py]        # relative to this file; recorded with every row
repetitions: 10
base_seed: 2901
time_cap: 3000
base:
  world.robots: 12
  world.targets: 60
  world.size: 25
  signal.comm: ideal
axes:
  distribution: [one_cluster, four_clusters]
  algorithm:
    rep_att: {controller.variant: rep_att}
    memory: {controller.variant: memory}
reference: rep_att
