name: sens_q1
description: >
  The sensitivity study at Q = 1 (issue 25, for C4): how much slower than Random Walk
  noisy Rep-Att without the filter (Q = 1) is, two clusters in the 50 m world, under each
  [choice] the depth at Q = 1 may depend on: the noise as a bound instead of a standard
  deviation, the ambient level per source or once, override against multiply, the queue
  restart after each random turn, the homing rule and the turn rate; the sliding and
  adjacent filters, which at Q = 1 are the block filter (SPEC eq 3), as a control whose
  runs must equal the default's; and noise-free sound at Q = 1 (the noise's whole cost).
  Random Walk hears nothing, so it runs only under the choices that act on the world.
repetitions: 30
base_seed: 1009
time_cap: 5000
base: {world.size: 50, signal.comm: noisy_sound, signal.queue: 1}
axes:
  distribution: [two_clusters]
  algorithm:
    random_walk: {controller.variant: random_walk}
    rep_att: {controller.variant: rep_att}
  choice:
    default: {}
    noise_bound: {signal.noise_kind: bound}
    ambient_once: {signal.sound_model: physical}
    combine_multiply: {controller.combine: multiply}
    restart_on_turn: {signal.filter_restart: search_and_turn}
    sliding_filter: {signal.filter: sliding}
    adjacent_filter: {signal.filter: adjacent}
    homing_full: {controller.homing_rule: full}
    homing_empty_view: {controller.homing_rule: full_or_empty_view}
    turn_rate_3_14: {robot.turn_rate: 3.14}
    instant_turns: {robot.turn_rate: .inf}
    noise_free_q1: {signal.comm: sound}
exclude:
  - algorithm: random_walk
    choice: [noise_bound, ambient_once, combine_multiply, restart_on_turn, sliding_filter, adjacent_filter,
             noise_free_q1]
reference: random_walk
compare: [[rep_att, random_walk]]
common_seeds_over: [choice]   # each choice runs on the default's seeds: differences are the choice's
