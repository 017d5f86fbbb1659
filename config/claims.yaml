# The paper's claims as its text states them (issue 12), the numbers they quote and the
# explanation of any difference; read by `repatt-experiments reproduce`
# (repatt_ros/tools/experiments/reproduction/report.py), which computes the project's numbers, tests
# and verdicts from the committed tables. The checks themselves are code
# (repatt_ros/tools/experiments/reproduction/claims.py); the numbers they compare with are here.
# `tolerance`: per number the paper quotes, the relative band a value check allows around
# it (0.10: the ratio within +-10 % of the paper's); a number without one gets 0.10.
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
      holds on four; on uniform targets it is not shown, and there even the point
      estimate has Rep-Att slower than Repeller: with no clusters there is nothing for
      attraction to add, and spreading the robots is all that helps (C2). The paper's
      largest p (0.028) is also on uniform, so both find uniform the hardest case, but
      here the direction itself is not shown there.
    facts:
      - {says: "Against Random Walk the claim holds on all five distributions", part: vs Random Walk,
         verdict: reproduced}
      - {says: "on uniform targets it is not shown", check: "uniform: Rep-Att < Repeller", outcome: not shown}
      - {says: "even the point estimate has Rep-Att slower than Repeller", check: "uniform: Rep-Att < Repeller",
         estimate: above 1}
      - {says: "Against Repeller it holds on four", part: vs Repeller, verdict: reproduced in part}
      - {says: "Against Repeller it holds on four", part: vs Repeller, holds: 4}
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
      repulsion helps only together with attraction: alone it is not shown to help there
      (Selective Repulsion against Random Walk).
    facts:
      - {says: "On four clusters repulsion helps only together with attraction",
         check: "four clusters: adding repulsion helps", outcome: holds}
      - {says: "alone it is not shown to help there", compare: [selective_repulsion, random_walk],
         distribution: four_clusters, outcome: not shown}
  C3:
    title: Rep-Att close to the Global Detector
    experiment: exp 1
    statement: >-
      Rep-Att takes only 17.77 % (two clusters) and 17.96 % (four clusters) more time than
      the Global Detector.
    paper: {two_clusters: 17.77, four_clusters: 17.96}
    tolerance: {two_clusters: 0.10, four_clusters: 0.10}
    evidence: >-
      On both layouts the project's Rep-Att takes less extra time over the Global Detector
      than the paper's, but neither estimate is precise enough to lie inside or outside
      the band around the paper's number: the claim is not shown either way. On two
      clusters the difference from the Global Detector is not even significant. How long
      the Global Detector and Rep-Att take over the last, scattered targets depends on the
      homing rule for partial loads, which the paper does not state (SPEC section 5,
      default `full_or_timeout`, 60 s); sens_gd runs both under each rule. With a 30-s
      timeout the four-cluster difference lies inside the band around the paper's number
      (it holds there), and with 120 s it shrinks on both layouts. The Global Detector's
      other reading, robots that claim targets so that two never head for the same one
      (`world.target_claims`), is faster: against it Rep-Att's extra time lies inside the
      band around the paper's number on two clusters (it holds) and outside it on four
      clusters (it differs). Which Global Detector the paper ran decides C3.
    facts:
      - {says: "On both layouts the project's Rep-Att takes less extra time over the Global Detector than the paper's",
         check: "two clusters: Rep-Att over Global Detector", estimate: below paper}
      - {says: "On both layouts the project's Rep-Att takes less extra time over the Global Detector than the paper's",
         check: "four clusters: Rep-Att over Global Detector", estimate: below paper}
      - {says: "the claim is not shown either way", claim: not shown}
      - {says: "On two clusters the difference from the Global Detector is not even significant",
         check: "two clusters: Rep-Att over Global Detector", ci_contains: 1.0}
      - {says: "With a 30-s timeout the four-cluster difference lies inside the band around the paper's number",
         under: "the Global Detector's definition", check: "four clusters: Rep-Att over Global Detector",
         at: choice=timeout_30s, outcome: holds}
      - {says: "with 120 s it shrinks on both layouts", under: "the Global Detector's definition",
         check: "two clusters: Rep-Att over Global Detector", below_default: [choice=timeout_120s]}
      - {says: "with 120 s it shrinks on both layouts", under: "the Global Detector's definition",
         check: "four clusters: Rep-Att over Global Detector", below_default: [choice=timeout_120s]}
      - {says: "inside the band around the paper's number on two clusters (it holds)",
         under: "the Global Detector's definition", check: "two clusters: Rep-Att over Global Detector",
         at: choice=target_claims, outcome: holds}
      - {says: "outside it on four clusters (it differs)", under: "the Global Detector's definition",
         check: "four clusters: Rep-Att over Global Detector", at: choice=target_claims, outcome: differs}
      - {says: "is faster", under: "the Global Detector's definition",
         check: "two clusters: Rep-Att over Global Detector", largest_at: choice=target_claims}
      - {says: "is faster", under: "the Global Detector's definition",
         check: "four clusters: Rep-Att over Global Detector", largest_at: choice=target_claims}
  C4:
    title: Noise breaks Q = 1, the filter repairs it, Q = 40 is best
    experiment: exp 2
    statement: >-
      With noisy sound and no filter (Q = 1) Rep-Att is about five times slower than
      Random Walk; the filter repairs it; Q = 40 is best.
    paper: {q1_ratio: 5.0}
    tolerance: {q1_ratio: 0.10}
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
    tolerance: {worse_than_noiseless_max: 0.10, beats_rw_uniform: 0.10, beats_rw_one_cluster: 0.10}
    evidence: >-
      "Worse than noiseless" is read as 100 (T_noisy / T_noiseless - 1) (the headline) and
      "beats Random Walk by" as 100 (1 - T_noisy / T_RW), the normalised reading of the
      paper's figures; the other reading of the bound, 100 (1 - T_noiseless / T_noisy), is
      tabulated below. Noisy Rep-Att is slower than Random Walk on four clusters and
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
  C6:
    title: The advantage grows with the world
    experiment: exp 4
    statement: >-
      Rep-Att's advantage over Random Walk grows with the world in every distribution but
      uniform; noisy Q40 beats noiseless Q1 on four clusters and uniform.
    paper: {}
    evidence: >-
      The advantage is the time ratio Random Walk / Rep-Att; its growth is the ratio of
      that ratio at 100 m to the one at 50 m (exp 4 against exp 3, the same target
      positions), tested by the delta method on the log mean times (four independent
      samples). The first half is reproduced in part: no growth is significantly a
      shrinking, but on some distributions the growth is not shown. The second half is
      contradicted: at 100 m, as at 50 m (C5), noisy Q = 40 is slower than noiseless
      Q = 1 on four clusters and uniform. In the project's model noiseless Q = 1 reads the
      exact gradient every step, so the noisy filter could only win if averaging helped
      by itself; the sensitivity study separates the two, and the table below shows the
      filter's delay, not the noise, as the cost.
    facts:
      - {says: "The first half is reproduced in part", part: advantage grows with the world,
         verdict: reproduced in part}
      - {says: "no growth is significantly a shrinking", part: advantage grows with the world, none: opposite}
      - {says: "The second half is contradicted", part: noisy Q40 beats noiseless Q1 at 100 m,
         verdict: contradicted}
      - {says: "the table below shows the filter's delay, not the noise, as the cost", filter_costs_more: true}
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
