name: sens_choices
description: >
  Sensitivity of the outcome to each [choice] of SPEC (formerly exp6_choices, still its
  alias): the five distributions, Rep-Att vs Random Walk with noisy sound, Q = 40 (the
  paper's realistic set-up), under each option: homing rule and its timeout, ambient
  per source vs once, block vs sliding vs adjacent filter, queue restart after each
  random turn, override vs multiply, turn rate, nest radius, cluster radius and
  distance, the avoidance turn (exactly the outward normal; a random turn), the
  pick-up distance, noise as a bound; and the noise apart from the filter
  (noise-free sound at Q = 40 and at Q = 1 beside the noisy Q = 40 default). Random
  Walk hears nothing, so it runs only under the choices that act on the world; the
  cluster choices leave the uniform layout as it is and do not run there.
repetitions: 30
base_seed: 1006
time_cap: 5000
base: {world.size: 50, signal.comm: noisy_sound, signal.queue: 40}
axes:
  distribution: [one_cluster, two_clusters, four_clusters, uniform, half_cluster]
  algorithm:
    random_walk: {controller.variant: random_walk}
    rep_att: {controller.variant: rep_att}
  choice:
    default: {}
    homing_full: {controller.homing_rule: full}
    homing_empty_view: {controller.homing_rule: full_or_empty_view}
    timeout_30s: {controller.homing_timeout: 30.0}
    timeout_120s: {controller.homing_timeout: 120.0}
    turn_rate_3_14: {robot.turn_rate: 3.14}
    instant_turns: {robot.turn_rate: .inf}
    nest_radius_1m: {world.nest_radius: 1.0}
    cluster_radius_5m: {world.cluster_radius: 5.0}
    cluster_distance_12m: {world.cluster_distance: 12.0}
    avoid_exact_normal: {controller.avoid_spread_deg: 0.0}
    avoid_random_turn: {controller.avoid_turn: random_turn}
    pickup_margin_0_1m: {controller.pickup_margin: 0.1}
    ambient_once: {signal.sound_model: physical}
    sliding_filter: {signal.filter: sliding}
    adjacent_filter: {signal.filter: adjacent}
    restart_on_turn: {signal.filter_restart: search_and_turn}
    combine_multiply: {controller.combine: multiply}
    noise_bound: {signal.noise_kind: bound}
    noise_free_q40: {signal.comm: sound}
    noise_free_q1: {signal.comm: sound, signal.queue: 1}
exclude:
  - algorithm: random_walk
    choice: [ambient_once, sliding_filter, adjacent_filter, restart_on_turn, combine_multiply,
             noise_bound, noise_free_q40, noise_free_q1]
  - {distribution: uniform, choice: [cluster_radius_5m, cluster_distance_12m]}
reference: random_walk
compare: [[rep_att, random_walk]]
common_seeds_over: [choice]   # each choice runs on the default's seeds: differences are the choice's
