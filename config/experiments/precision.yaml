name: precision
description: >
  The precision run of the reproduction report: the cells of every check of C1-C6 that was
  "not shown" at the paper's 30 repetitions under any rule set so far, run again on new
  seeds. The plan (rule set 3, issue 32): each check not shown is planned at the effect
  observed in the 30-run tables, n for 80 % power, at least 30
  (repatt_ros/tools/experiments/stats/power.py); a check needing more than 500 a side is
  out of reach and is not re-run with fewer. REPRODUCTION.md evaluates each planned check
  on the first n repetitions of its cells (Holm over the re-run checks) and every check with
  cells here on all runs pooled, as a secondary reading; the paper's n stays the headline.
  repetitions (82) covers every planned n (64 and 73 at the tables committed at 6340ff8;
  test_power checks that it still does); the cells of the checks no longer planned (C1
  uniform against Repeller, C3, C5) stay for the pooled reading. Arms name the experiment
  whose cell they repeat: exp1 idealised (ideal comm), exp3 realistic sound (50 m), exp4
  the 100 m world.
repetitions: 82
base_seed: 1008
time_cap: 5000
base: {world.size: 50}
axes:
  distribution: [one_cluster, two_clusters, four_clusters, uniform, half_cluster]
  arm:
    exp1_rep_att: {controller.variant: rep_att, signal.comm: ideal}
    exp1_repeller: {controller.variant: repeller, signal.comm: ideal}
    exp1_global_detector: {controller.variant: global_detector, signal.comm: ideal}
    exp3_random_walk: {controller.variant: random_walk, signal.comm: sound}
    exp3_noiseless: {controller.variant: rep_att, signal.comm: sound, signal.queue: 1}
    exp3_noisy_q40: {controller.variant: rep_att, signal.comm: noisy_sound, signal.queue: 40}
    exp4_random_walk: {controller.variant: random_walk, signal.comm: sound, world.size: 100}
    exp4_noiseless: {controller.variant: rep_att, signal.comm: sound, signal.queue: 1, world.size: 100}
    exp4_noisy_q40: {controller.variant: rep_att, signal.comm: noisy_sound, signal.queue: 40, world.size: 100}
exclude:
  # C1 (uniform: Rep-Att against Repeller)
  - {distribution: uniform, arm: [exp1_global_detector, exp3_random_walk, exp3_noiseless, exp3_noisy_q40,
                                  exp4_random_walk, exp4_noiseless, exp4_noisy_q40]}
  # C3 (two clusters: Rep-Att against the Global Detector) and C5 (two clusters' bound)
  - {distribution: two_clusters, arm: [exp1_repeller, exp3_random_walk, exp4_random_walk, exp4_noiseless,
                                       exp4_noisy_q40]}
  # C3 (four clusters) and C6 (the noisy advantage, 50 m and 100 m)
  - {distribution: four_clusters, arm: [exp1_repeller, exp3_noiseless, exp4_noiseless]}
  # C5 (one cluster: the paper's maximum)
  - {distribution: one_cluster, arm: [exp1_rep_att, exp1_repeller, exp1_global_detector, exp3_random_walk,
                                      exp4_random_walk, exp4_noiseless, exp4_noisy_q40]}
  # C6 (half cluster: the noiseless advantage, 50 m and 100 m)
  - {distribution: half_cluster, arm: [exp1_rep_att, exp1_repeller, exp1_global_detector, exp3_noisy_q40,
                                       exp4_noisy_q40]}
