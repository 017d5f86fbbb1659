# The paper's claims as its text states them (issue 12), the numbers they quote and the
# explanation of any difference; read by `repatt-experiments reproduce`
# (repatt_ros/tools/experiments/reproduction/report.py), which computes the project's numbers, tests
# and verdicts from the committed tables. The checks themselves are code
# (repatt_ros/tools/experiments/reproduction/claims.py); the numbers they compare with are here.
#
# `rules`: the rules the checks are decided by (issue 32 item 2), frozen: the report prints
# the sha256 of their canonical JSON (repatt_ros/tools/experiments/reproduction/rules.py), and
# `history` tells every rule set so far, with the labels it gave and what changed and why.
# test/tools/test_reproduction_rules.py fails when `rules` changes without a new `history`
# entry carrying its hash. `rules.bands`: per number the paper quotes (keyed by claim and
# the number's name in `paper`), the relative band a check allows around it and the
# `quantity` it is on (percent: 100 (r - 1); reduction: 100 (1 - r); ratio: r).
rules:
  set: 3
  alpha: 0.05
  band: 0.10
  bands:
    C3: {two_clusters: {band: 0.10, quantity: percent}, four_clusters: {band: 0.10, quantity: percent}}
    C4: {q1_ratio: {band: 0.10, quantity: ratio}}
    C5: {worse_than_noiseless_max: {band: 0.10, quantity: percent}, beats_rw_uniform: {band: 0.10, quantity: reduction},
         beats_rw_one_cluster: {band: 0.10, quantity: reduction}}
    C6: {no_growth_on_uniform: {band: 0.10, quantity: ratio}}
  equivalence: 0.10
  censored_max: 0.20
  band_sensitivity: [0.05, 0.10, 0.15, 0.20]
  holm_family: [C1, C2, C3, C4, C5, C6]
  precision: {power: 0.80, min_n: 30, max_n: 500, effect: observed, holm: its own family, pooled: secondary}
  text: |-
    Each claim is split into the parts its sentence makes, each part into checks, and each
    check has one outcome, decided by the test printed beside it (30 repetitions per cell, as
    the paper ran). Two-sided tests decide at p < 0.05, one-sided ones at p < 0.025, so every
    outcome can also be read off the printed 95 % CI:

    - **holds**: a claimed difference is significant in the claimed direction (Welch's
      t-test on T90, two-sided); a claimed value has its CI inside its band (TOST: two
      one-sided tests on the log ratio); a claimed bound has its CI below the top of its
      band (one-sided test);
    - **differs**: a claimed value has its CI wholly outside its band (one-sided test);
    - **no difference (equivalent within ±10 %)**: a claimed difference (faster, grows) is
      not significant and TOST puts its ratio inside 1 ± 10 %, the equivalence band: the data
      rule out a difference as large as the rules count as one, so the claim of one is
      contradicted;
    - **opposite**: significant the other way: the other direction, a bound's CI wholly
      above the top of its band, a value's CI wholly on the other side of 1 from the paper's
      number;
    - **not shown**: no test decided (a wide CI never counts as agreement);
    - **not decidable (censored)**: a side of the comparison has more than 20 % of its runs
      censored (no T90 by the time cap): no decision is taken on restricted means; the
      check prints the censored shares, the log-rank p and the ratio over the finished runs;
    - **untested**: no data can test it (no run committed).

    Bands: a number the paper quotes is judged on the quantity it quotes, within ±10 %
    (relative) of it, declared per check in `rules.bands` of `config/claims.yaml`: a
    percentage on the percentage (C3's 17.77 % more time: 15.99 to 19.55 %; C5's 10.38 %
    less time: 9.34 to 11.42 %), a ratio on the ratio (C4's about 5x: 4.5 to 5.5x). One
    tolerance per number: a bound the paper states is judged against the top of that
    number's band (C5's at most 39.30 % worse: at most 43.23 %), so that a value inside its
    band never breaks its own bound. The band-sensitivity table gives every band-dependent
    check's outcome at ±5, ±10, ±15 and ±20 %.

    A part is labelled *reproduced* when every check holds; *contradicted* when every
    tested check differs, is opposite or shows no difference, *contradicted in part* when
    some do (a contradicted check always shows in the label); *reproduced in part* when some
    hold and none is contradicted; *not shown* when none was decided (not decidable counts
    as not shown); *untested* when none was tested. A claim is labelled from its parts by
    the same rule, and names its untested parts (an untested part keeps it from
    *reproduced*).

    Censored runs are never dropped: in a cell with one (at most 20 % of a side), the
    difference is tested by the log-rank test and the ratios are of restricted mean times
    up to the cap (the area under the Kaplan-Meier curve); beyond 20 % on a side the check
    is not decidable. Ratios are otherwise of mean T90 (a / b) with 95 % CI by the delta
    method on the log of the means (Welch-Satterthwaite df); a growth of a ratio (C2, C6)
    is the ratio of two such ratios, tested by the delta method (normal approximation,
    four independent samples of 30).

    Multiple testing: the headline labels use each test at its own level, as the paper
    tested its claims. Beside them, every decidable check of C1-C6 is Holm-corrected as one
    family (one-sided p doubled to enter it), and the labels under Holm are given too: a
    decided outcome whose corrected p misses its level becomes *not shown*.

    Precision: every check of C1-C6 that is not shown at 30 repetitions is planned for the
    n that gives 80 % power to decide it at the effect observed in the 30-run tables (at
    least 30, at most 500), and evaluated on the first n repetitions of the precision run
    (`reports/precision`, new seeds). Where that n is out of reach (over 500, or over the
    precision run's repetitions) the report says so and the check is not re-run with fewer.
    The re-run checks are Holm-corrected as their own family for the precision column. All
    runs of a check pooled (the 30-run table with the precision run) are a secondary
    reading, labelled so, never a verdict.


# Every rule set so far (issue 32 item 2): the commit it came in, when it was written
# against the data, what changed and why, and the labels it gave on the committed tables
# (sets 1 and 2: their own code run on the tables committed now, whose main tables are the
# ones they labelled; the last set's labels are computed by the report). A change of
# `rules` needs a new entry here with the new hash (test/tools/test_reproduction_rules.py).
history:
  - set: 1
    commit: 3ada079
    written: >-
      at 15188a0 (issue 12), after the first 30-run tables (7bc35fb, d609e50); in force, on the
      30-run tables of 6340ff8, until 3ada079
    changed: >-
      the first rules: a difference holds when Welch's t-test on the runs that reached 90 % is
      significant; a value holds when the paper's number lies inside the 95 % CI; a bound holds
      when the estimate keeps it; a part is contradicted when any check is opposite; censored
      runs dropped
    why: the report's first rules (issue 12)
    labels: {C1: partly, C2: reproduced, C3: not reproduced, C4: partly, C5: contradicted, C6: partly,
             C7: reproduced, C8: not reproduced}
  - set: 2
    commit: 00e4f09
    written: after the 30-run tables of 6340ff8 and before the precision run (65fcfee, 5ea10e9)
    changed: >-
      values by TOST inside the paper's number +-10 % of the ratio; bounds by one-sided tests;
      labels that show every contradicted part and name untested ones; Holm over C1-C6 beside
      the headline; censored runs kept (log-rank, restricted means); later (65fcfee-cde4aff,
      no change of rule) the precision column at n80 of the paper's effect
    why: >-
      issue 25's referee: a wide CI counted as agreement (imprecise data won), a bound held on
      its estimate without a test, dropped censored runs biased the means, a contradicted part
      could hide behind "partly"
    labels: {C1: reproduced in part, C2: reproduced, C3: not shown, C4: contradicted in part,
             C5: contradicted in part, C6: contradicted in part, C7: reproduced in part, C8: untested}
  - set: 3
    commit: bb2afd8
    hash: 3ffe0ea8f456bc3d66aa8bf4b895092b8d144186260f68394db4298a08cb2384
    written: >-
      after every committed table, the precision run included (its first run, at 5ea10e9;
      rerun from empty under this plan at 1b46c2d: all 1,476 rows the same but their speed)
    changed: >-
      bands on the quantity the paper quotes (a percentage on the percentage), per check; a
      bound judged against the top of its number's band (one tolerance per number); "no
      difference" when a directional check is not significant and TOST puts it inside 1 +- 10 %;
      no decision on restricted means beyond 20 % censored on a side ("not decidable
      (censored)"), in the sensitivity tables too; C6's "but uniform" as a check; precision
      planned at the observed effect (at least 30; out of reach said, not re-run with fewer),
      Holm over its own family, all runs pooled as a secondary reading
    why: >-
      issue 32's referee: verdicts moved with a band on the ratio that was not the paper's
      quantity (C3 and C5), a bound and a value of one number were judged differently, a
      directional check had no equivalence outcome (C1 uniform against Repeller), restricted
      means under heavy censoring decided checks (sens_gd, sens_choices), the precision plan
      mixed the paper's and the observed effect and was not corrected for its own tests


# The deviations from the paper's method the committed runs take (issue 32 item 9): every
# [choice] of config/params.yaml (where the paper is silent or ambiguous) at bb2afd8, with
# its default, which every committed run ran with (the runs of 6340ff8 predate
# world.target_claims, whose default is their behaviour); the report's head lists them.
# test/tools/test_reproduction_rules.py checks that each is still a [choice] of
# config/params.yaml with this default.
deviations:
  - {key: robot.turn_rate, default: "1.57",
     meaning: "rad/s, rotations in place; .inf turns in one control step"}
  - {key: controller.combine, default: "override",
     meaning: "override (Algorithm 1 literally) or multiply"}
  - {key: controller.homing_rule, default: "full_or_timeout",
     meaning: "full or full_or_empty_view or full_or_timeout"}
  - {key: controller.avoid_turn, default: "normal",
     meaning: "normal (outward normal + U(-spread, spread)) or random_turn (heading + N(turn_mean, turn_std))"}
  - {key: controller.pickup_margin, default: "0.0",
     meaning: "m, a target is reached within robot.radius + this of the robot's centre (0: it touches the disc); the worlds grant the pick-up within the same reach"}
  - {key: signal.noise_kind, default: "std",
     meaning: "std (1 - N(0, noise_std)) or bound (1 - U(-noise_std, noise_std))"}
  - {key: signal.sound_model, default: "literal",
     meaning: "literal (ambient per source, cut at c_max) or physical (ambient once, no cut-off, noise on the total)"}
  - {key: signal.filter, default: "block",
     meaning: "block (non-overlapping queues) or sliding or adjacent (last Q vs the Q before, every step)"}
  - {key: signal.filter_restart, default: "search",
     meaning: "search (queues restart on entering searching) or search_and_turn (also when each random turn ends)"}
  - {key: world.nest_radius, default: "0.5",
     meaning: "m"}
  - {key: world.cluster_radius, default: "3.0",
     meaning: "m, radius of a target cluster"}
  - {key: world.cluster_distance, default: "17.0",
     meaning: "m, distance of the cluster centres from the nest"}
  - {key: world.uniform_margin, default: "2.0",
     meaning: "m, uniform targets keep this clear of the nest and the walls"}
  - {key: world.target_claims, default: "false",
     meaning: "the Global Detector's reading: false, every robot sees the nearest remaining target (SPEC); true, robots in index order each claim the nearest target they see, hidden from the robots after them that step (a robot processing or full claims none); other variants ignore it"}
  - {key: run.idealized_form, default: "per_trip",
     meaning: "eq 6: per_trip (hops counted on every trip) or printed (as printed: once)"}

claims:
  C1:
    title: Rep-Att beats Random Walk and Repeller
    experiment: exp 1
    statement: >-
      Rep-Att beats Random Walk and Repeller on all five distributions, significantly
      (largest p = 0.028, on uniform).
    paper: {largest_p: 0.028}
    evidence: >-
      Against Random Walk the claim holds on all five distributions. Against Repeller it
      holds on four; on uniform targets the data show no difference between the two
      (equivalent within ±10 %), and the point estimate even has Rep-Att slower than
      Repeller: with no clusters there is nothing for attraction to add, and spreading the
      robots is all that helps (C2). The paper's largest p (0.028) is on uniform; here
      uniform has the largest p against Repeller, where Rep-Att is not faster at all, while
      against Random Walk the largest p is on four clusters.
    facts:
      - {says: "Against Random Walk the claim holds on all five distributions", part: vs Random Walk,
         verdict: reproduced}
      - {says: "on uniform targets the data show no difference between the two",
         check: "uniform: Rep-Att < Repeller", outcome: no difference}
      - {says: "the point estimate even has Rep-Att slower than Repeller", check: "uniform: Rep-Att < Repeller",
         estimate: above 1}
      - {says: "Against Repeller it holds on four", part: vs Repeller, holds: 4}
      - {says: "Against Repeller it holds on four", part: vs Repeller, verdict: contradicted in part}
      - {says: "uniform has the largest p against Repeller", part: vs Repeller, largest_p_at: uniform}
      - {says: "against Random Walk the largest p is on four clusters", part: vs Random Walk,
         largest_p_at: four_clusters}
  C2:
    title: Repulsion helps on spread targets, attraction on clustered ones
    experiment: exp 1
    statement: >-
      Repulsion is most useful when targets are less clustered (four clusters, uniform);
      attraction when densely clustered (one cluster).
    paper: {}
    evidence: >-
      The gains are read from exp 1 as ratios of mean T90: adding repulsion to attraction
      (Selective Attraction / Rep-Att), adding attraction to repulsion (Selective
      Repulsion / Rep-Att), and each behaviour alone against Random Walk. On four clusters
      repulsion helps only together with attraction: alone it makes no difference there
      (Selective Repulsion against Random Walk, equivalent within ±10 %).
    facts:
      - {says: "On four clusters repulsion helps only together with attraction",
         check: "four clusters: adding repulsion helps", outcome: holds}
      - {says: "alone it makes no difference there", compare: [selective_repulsion, random_walk],
         distribution: four_clusters, outcome: no difference}
  C3:
    title: Rep-Att close to the Global Detector
    experiment: exp 1
    statement: >-
      Rep-Att takes only 17.77 % (two clusters) and 17.96 % (four clusters) more time than
      the Global Detector.
    paper: {two_clusters: 17.77, four_clusters: 17.96}
    readings_under: the Global Detector's definition
    readings:
      choice=default: the default, `full_or_timeout` with T = 60 s (sens_gd's own seeds)
      choice=timeout_30s: home after 30 s with a partial load and no target in view
      choice=timeout_120s: home after 120 s
      choice=homing_full: home only when full
      choice=homing_empty_view: home when full or when no target is in view
      choice=target_claims: the claiming Global Detector (two robots never head for the same target)
    evidence: >-
      On both layouts the project's Rep-Att takes less extra time over the Global Detector
      than the paper's, and the 95 % CIs lie wholly below the bands around the paper's
      numbers (their upper ends +9.6 % and +12.3 %, the bands from +15.99 % and +16.16 %):
      the extra time differs from the paper's on both layouts. On two clusters the
      difference from the Global Detector is not even significant. All runs of the default
      pooled, the precision run's beside exp 1's (a secondary reading), say the same. How
      long the Global Detector and Rep-Att take over the last, scattered targets depends on
      the homing rule for partial loads, which the paper does not state (SPEC section 5,
      default `full_or_timeout`, 60 s), and on whether the Global Detector's robots claim
      targets; sens_gd runs each reading, and the table of readings below gives both checks
      under each. No tested reading makes both layouts hold. With a 30-s timeout the
      four-cluster estimate comes close to the paper's number (not shown either way) while
      two clusters still differs; with 120 s the point estimates are lower on both layouts,
      but not significantly so. Under the homing rules `full` and `full_or_empty_view` too
      many runs are censored to decide. The claiming Global Detector is faster: against it
      two clusters comes close (not shown) while four clusters differs, above the band.
    facts:
      - {says: "the 95 % CIs lie wholly below the bands around the paper's numbers",
         check: "two clusters: Rep-Att over Global Detector", outcome: differs, ci: below paper}
      - {says: "the 95 % CIs lie wholly below the bands around the paper's numbers",
         check: "four clusters: Rep-Att over Global Detector", outcome: differs, ci: below paper}
      - {says: "the extra time differs from the paper's on both layouts", claim: contradicted}
      - {says: "On two clusters the difference from the Global Detector is not even significant",
         check: "two clusters: Rep-Att over Global Detector", ci_contains: 1.0}
      - {says: "No tested reading makes both layouts hold", under: "the Global Detector's definition",
         none_all: holds}
      - {says: "With a 30-s timeout the four-cluster estimate comes close to the paper's number (not shown either way)",
         under: "the Global Detector's definition", check: "four clusters: Rep-Att over Global Detector",
         at: choice=timeout_30s, outcome: not shown}
      - {says: "while two clusters still differs", under: "the Global Detector's definition",
         check: "two clusters: Rep-Att over Global Detector", at: choice=timeout_30s, outcome: differs}
      - {says: "with 120 s the point estimates are lower on both layouts", under: "the Global Detector's definition",
         check: "two clusters: Rep-Att over Global Detector", below_default: [choice=timeout_120s]}
      - {says: "with 120 s the point estimates are lower on both layouts", under: "the Global Detector's definition",
         check: "four clusters: Rep-Att over Global Detector", below_default: [choice=timeout_120s]}
      - {says: "but not significantly so", under: "the Global Detector's definition",
         check: "two clusters: Rep-Att over Global Detector", vs_default: [choice=timeout_120s], significant: false}
      - {says: "but not significantly so", under: "the Global Detector's definition",
         check: "four clusters: Rep-Att over Global Detector", vs_default: [choice=timeout_120s], significant: false}
      - {says: "too many runs are censored to decide", under: "the Global Detector's definition",
         check: "two clusters: Rep-Att over Global Detector", at: choice=homing_full, outcome: not decidable (censored)}
      - {says: "too many runs are censored to decide", under: "the Global Detector's definition",
         check: "four clusters: Rep-Att over Global Detector", at: choice=homing_full,
         outcome: not decidable (censored)}
      - {says: "too many runs are censored to decide", under: "the Global Detector's definition",
         check: "two clusters: Rep-Att over Global Detector", at: choice=homing_empty_view,
         outcome: not decidable (censored)}
      - {says: "too many runs are censored to decide", under: "the Global Detector's definition",
         check: "four clusters: Rep-Att over Global Detector", at: choice=homing_empty_view,
         outcome: not decidable (censored)}
      - {says: "The claiming Global Detector is faster", under: "the Global Detector's definition",
         check: "two clusters: Rep-Att over Global Detector", largest_at: choice=target_claims}
      - {says: "The claiming Global Detector is faster", under: "the Global Detector's definition",
         check: "four clusters: Rep-Att over Global Detector", largest_at: choice=target_claims}
      - {says: "against it two clusters comes close (not shown)", under: "the Global Detector's definition",
         check: "two clusters: Rep-Att over Global Detector", at: choice=target_claims, outcome: not shown}
      - {says: "while four clusters differs, above the band", under: "the Global Detector's definition",
         check: "four clusters: Rep-Att over Global Detector", at: choice=target_claims, outcome: differs}
  C4:
    title: Noise breaks Q = 1, the filter repairs it, Q = 40 is best
    experiment: exp 2
    statement: >-
      With noisy sound and no filter (Q = 1) Rep-Att is about five times slower than
      Random Walk; the filter repairs it; Q = 40 is best.
    paper: {q1_ratio: 5.0}
    evidence: >-
      The shape of the curve is reproduced (Q = 1 far slower than Random Walk, falling to a
      minimum near Q = 40, rising again), its depth at Q = 1 is not: noisy Q = 1 is about
      three times slower than Random Walk here, not five. At Q = 1 the block, sliding and
      adjacent filters are one and the same (SPEC eq 3 on the last two readings), so the
      filter cannot set the depth; in sens_q1 their runs are the default's, run for run.
      sens_q1 varies at Q = 1 each [choice] the depth may depend on (the noise as a bound,
      the ambient level once, multiplying instead of overriding, the queue restart, the
      homing rule, the turn rate): under every one of them noisy Q = 1 still differs from
      five times Random Walk. Multiplying the probabilities comes closest, and faster
      turns make Q = 1 less bad; the sensitivity study at Q = 40 (sens_choices) runs noisy
      Rep-Att at Q = 40 only.
    facts:
      - {says: "The shape of the curve is reproduced", part: the filter repairs it, verdict: reproduced}
      - {says: "The shape of the curve is reproduced", part: Q = 40 is best, verdict: reproduced}
      - {says: "its depth at Q = 1 is not", check: "two clusters: noisy Q1 / Random Walk", outcome: differs}
      - {says: "not five", check: "two clusters: noisy Q1 / Random Walk", estimate: below paper}
      - {says: "At Q = 1 the block, sliding and adjacent filters are one and the same", filters_same_at_q: 1}
      - {says: "in sens_q1 their runs are the default's, run for run", under: sensitivity at Q = 1,
         same_as_default: [sliding_filter, adjacent_filter]}
      - {says: "under every one of them noisy Q = 1 still differs from five times Random Walk",
         under: sensitivity at Q = 1, check: "two clusters: noisy Q1 / Random Walk", outcome: differs}
      - {says: "Multiplying the probabilities comes closest", under: sensitivity at Q = 1,
         check: "two clusters: noisy Q1 / Random Walk", largest_at: choice=combine_multiply}
      - {says: "faster turns make Q = 1 less bad", under: sensitivity at Q = 1,
         check: "two clusters: noisy Q1 / Random Walk", below_default: [choice=turn_rate_3_14, choice=instant_turns]}
      - {says: "runs noisy Rep-Att at Q = 40 only", sensitivity_queues: [40]}
  C5:
    title: Noisy Rep-Att with the filter still beats Random Walk
    experiment: exp 3
    statement: >-
      Noisy Q40 is at most 39.30 % worse than noiseless (one cluster), and noisy Rep-Att
      still beats Random Walk by 10.38 % (uniform) to 52.27 % (one cluster).
    paper: {worse_than_noiseless_max: 39.30, beats_rw_uniform: 10.38, beats_rw_one_cluster: 52.27}
    evidence: >-
      "Worse than noiseless" is read as 100 (T_noisy / T_noiseless - 1) (the headline) and
      "beats Random Walk by" as 100 (1 - T_noisy / T_RW), the normalised reading of the
      paper's figures; the other reading of the bound, 100 (1 - T_noiseless / T_noisy), is
      tabulated below. The bound is judged against the top of its number's band, +43.23 %,
      the tolerance the value check of the same number has: it is exceeded on one cluster,
      where the maximum itself lies above its band, and not shown either way on two
      clusters. Noisy Rep-Att is slower than Random Walk on four clusters and
      uniform, exactly where attraction alone gains nothing even without noise (Selective
      Attraction against Random Walk in the table of C2, exp 1). What noisy Q = 40 loses
      is not the noise: in the sensitivity study, noise-free sound at Q = 40 is about as
      slow as noisy sound at Q = 40, and the filter's delay (noise-free Q = 40 against
      noise-free Q = 1) costs more than the noise on every distribution (the table
      below). Whether the loss to Random Walk is the one fixed layout draw or the start
      rings is what exp7_robustness varies; whether it is a [choice] (the noise's form,
      the filter, the ambient level per source, the homing rule) is what the sensitivity
      study varies: see the tables below.
    facts:
      - {says: "Noisy Rep-Att is slower than Random Walk on four clusters and uniform",
         check: "four clusters: noisy Q40 < Random Walk", outcome: opposite}
      - {says: "Noisy Rep-Att is slower than Random Walk on four clusters and uniform",
         check: "uniform: noisy Q40 < Random Walk", outcome: opposite}
      - {says: "the filter's delay (noise-free Q = 40 against noise-free Q = 1) costs more than the noise on every distribution",
         filter_costs_more: true}
      - {says: "noise-free sound at Q = 40 is about as slow as noisy sound at Q = 40", noise_not_shown: true}
      - {says: "it is exceeded on one cluster", check: "one cluster: noisy Q40 over noiseless Q1", outcome: opposite}
      - {says: "where the maximum itself lies above its band", check: "one cluster: the paper's maximum",
         outcome: differs, ci: above paper}
      - {says: "not shown either way on two clusters", check: "two clusters: noisy Q40 over noiseless Q1",
         outcome: not shown}
  C6:
    title: The advantage grows with the world
    experiment: exp 4
    statement: >-
      Rep-Att's advantage over Random Walk grows with the world in every distribution but
      uniform; noisy Q40 beats noiseless Q1 on four clusters and uniform.
    paper: {no_growth_on_uniform: 1.0}
    evidence: >-
      The advantage is the time ratio Random Walk / Rep-Att; its growth is the ratio of
      that ratio at 100 m to the one at 50 m (exp 4 against exp 3, the same target
      positions), tested by the delta method on the log mean times (four independent
      samples). The first half is reproduced in part: no growth is significantly a
      shrinking, but on some distributions the growth is not shown. Its exception is
      reproduced: on uniform the advantage does not grow, for noiseless Q = 1 and noisy
      Q = 40 alike (growth at most 1 within its ±10 % band). The second half is
      contradicted: at 100 m, as at 50 m (C5), noisy Q = 40 is slower than noiseless
      Q = 1 on four clusters and uniform. In the project's model noiseless Q = 1 reads the
      exact gradient every step, so the noisy filter could only win if averaging helped
      by itself. The sensitivity study separates the two at 50 m only: there the filter's
      delay, not the noise, is the cost (the table below, C5's); no run separates them at
      100 m.
    facts:
      - {says: "The first half is reproduced in part", part: advantage grows with the world,
         verdict: reproduced in part}
      - {says: "no growth is significantly a shrinking", part: advantage grows with the world, none: opposite}
      - {says: "The second half is contradicted", part: noisy Q40 beats noiseless Q1 at 100 m,
         verdict: contradicted}
      - {says: "Its exception is reproduced", part: but not on uniform, verdict: reproduced}
      - {says: "The sensitivity study separates the two at 50 m only", sensitivity_worlds: [50]}
      - {says: "there the filter's delay, not the noise, is the cost", filter_costs_more: true}
  C7:
    title: The single robot finds the source
    experiment: exp 5
    statement: >-
      With Rep-Att the single robot spends significantly more time within 1 m of the
      source than with Random Walk, in simulation and on hardware.
    paper: {}
    evidence: >-
      Simulation here means both of the project's platforms: the fast engine
      (exp5_source_localisation) and the ROS 2 stack with the pybullet world
      (exp5_ros). No run on a real Turtlebot2 is committed, so the hardware part is
      untested.
    facts:
      - {says: "Simulation here means both of the project's platforms", part: in simulation, verdict: reproduced}
      - {says: "the hardware part is untested", part: on hardware, verdict: untested}
  C8:
    title: The fitted sound model
    experiment: exp 6
    statement: >-
      The fitted sound model is A0 = 140.5193, alpha = 0.1193, Ae = 48.1824, noise
      ratio 0.06.
    paper: {a0: 140.5193, alpha: 0.1193, ae: 48.1824, noise_ratio: 0.06}
    evidence: >-
      The fit needs recordings of a real microphone approaching a speaker. The project
      has the tool (`repatt-fit-sound`, SPEC 6.6) and uses the paper's values as its
      defaults, but no recording is committed, so this claim is untested.
    facts:
      - {says: "so this claim is untested", claim: untested}
