name: sens_gd
description: >
  The Global Detector's definition (issue 25, for C3): Rep-Att against the Global
  Detector, two and four clusters, idealised communication in the 50 m world, under
  each homing rule SPEC section 5 allows (the default full_or_timeout with T = 60 s,
  T = 30 s and 120 s, full, full_or_empty_view). SPEC defines the Global Detector as
  Random Walk with V_r = infinity; it always sees a target, so its partial loads go home
  by the rule alone, and the paper does not state the rule. And a second reading of the
  Global Detector itself: robots that claim targets, so that two never head for the
  same one (world.target_claims; Rep-Att, with its finite view, ignores it and repeats
  the default's runs).
repetitions: 30
base_seed: 1010
time_cap: 5000
base: {world.size: 50, signal.comm: ideal}
axes:
  distribution: [two_clusters, four_clusters]
  algorithm:
    rep_att: {controller.variant: rep_att}
    global_detector: {controller.variant: global_detector}
  choice:
    default: {}
    timeout_30s: {controller.homing_timeout: 30.0}
    timeout_120s: {controller.homing_timeout: 120.0}
    homing_full: {controller.homing_rule: full}
    homing_empty_view: {controller.homing_rule: full_or_empty_view}
    target_claims: {world.target_claims: true}
reference: global_detector
compare: [[rep_att, global_detector]]
common_seeds_over: [choice]   # each choice runs on the default's seeds: differences are the choice's
