name: exp6_choices
description: >
  Sensitivity of the outcome to each [choice] of SPEC: two clusters and uniform,
  Rep-Att vs Random Walk (noisy sound, Q = 40, the paper's realistic set-up) under
  each option: homing rule and its timeout, ambient per source vs once, block vs
  sliding filter, override vs multiply, turn rate.
repetitions: 30
base_seed: 1006
time_cap: 5000
base: {world.size: 50, signal.comm: noisy_sound, signal.queue: 40}
axes:
  distribution: [two_clusters, uniform]
  algorithm:
    random_walk: {controller.variant: random_walk}
    rep_att: {controller.variant: rep_att}
  choice:
    default: {}
    homing_full: {controller.homing_rule: full}
    homing_empty_view: {controller.homing_rule: full_or_empty_view}
    timeout_30s: {controller.homing_timeout: 30.0}
    timeout_120s: {controller.homing_timeout: 120.0}
    ambient_once: {signal.sound_model: physical}
    sliding_filter: {signal.filter: sliding}
    combine_multiply: {controller.combine: multiply}
    turn_rate_3_14: {robot.turn_rate: 3.14}
    instant_turns: {robot.turn_rate: .inf}
reference: random_walk
compare: [[rep_att, random_walk]]
common_seeds_over: [choice]   # each choice runs on the default's seeds: differences are the choice's
