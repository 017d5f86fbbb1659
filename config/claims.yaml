# The paper's claims as its text states them (issue 12), the numbers they quote and the
# explanation of any difference; read by `repatt-experiments reproduce`
# (sim_world/experiments/reproduction.py), which computes the project's numbers, tests
# and verdicts from the committed tables. The checks themselves are code
# (sim_world/experiments/reproduction_claims.py); the numbers they compare with are here.
claims:
  C1:
    title: Rep-Att beats Random Walk and Repeller
    experiment: exp 1
    statement: >-
      Rep-Att beats Random Walk and Repeller on all five distributions, significantly
      (largest p = 0.028, on uniform).
    paper: {largest_p: 0.028}
    evidence: >-
      Against Random Walk the claim holds everywhere. Against Repeller it fails only on
      uniform targets, where repulsion alone (Selective Repulsion, Repeller) is as good as
      Rep-Att: with no clusters there is nothing for attraction to add, and spreading the
      robots is all that helps (C2). The paper's largest p (0.028) is also on uniform, so
      the two results differ in degree, not in kind.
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
      repulsion helps only together with attraction: alone it gives nothing there
      (Selective Repulsion vs Random Walk).
  C3:
    title: Rep-Att close to the Global Detector
    experiment: exp 1
    statement: >-
      Rep-Att takes only 17.77 % (two clusters) and 17.96 % (four clusters) more time than
      the Global Detector.
    paper: {two_clusters: 17.77, four_clusters: 17.96}
    evidence: >-
      The project's Rep-Att comes closer to the Global Detector than the paper's (on two
      clusters the difference is not even significant): the difference is in the
      method's favour, so the claim's point, that Rep-Att nearly matches a robot that
      sees every target, holds more strongly than the paper's numbers say. How long the
      Global Detector and Rep-Att take over the last, scattered targets depends on the
      homing rule for partial loads, which the paper does not state (SPEC section 5,
      default `full_or_timeout`); the sensitivity study varies it for Random Walk and
      Rep-Att.
  C4:
    title: Noise breaks Q = 1, the filter repairs it, Q = 40 is best
    experiment: exp 2
    statement: >-
      With noisy sound and no filter (Q = 1) Rep-Att is about five times slower than
      Random Walk; the filter repairs it; Q = 40 is best.
    paper: {q1_ratio: 5.0}
    evidence: >-
      The shape of the curve is reproduced (Q = 1 far slower than Random Walk, falling to a
      minimum near Q = 40, rising again), its depth at Q = 1 is not. How bad Q = 1 is
      depends on how large the noise is against the gradient: the noise as a standard
      deviation of 0.06 (SPEC eq 5, the default) against a bound (1 - U(-0.06, 0.06)), and
      the block filter against a sliding or adjacent one, are [choice]s varied by the
      sensitivity study.
  C5:
    title: Noisy Rep-Att with the filter still beats Random Walk
    experiment: exp 3
    statement: >-
      Noisy Q40 is at most 39.30 % worse than noiseless (one cluster), and noisy Rep-Att
      still beats Random Walk by 10.38 % (uniform) to 52.27 % (one cluster).
    paper: {worse_than_noiseless_max: 39.30, beats_rw_uniform: 10.38, beats_rw_one_cluster: 52.27}
    evidence: >-
      "Worse than noiseless" is read as 100 (T_noisy / T_noiseless - 1) and "beats Random
      Walk by" as 100 (1 - T_noisy / T_RW), the normalised reading of the paper's
      figures. Noisy Rep-Att loses to Random Walk exactly where attraction alone gains
      nothing even without noise (four clusters and uniform: Selective Attraction vs
      Random Walk in the table of C2, exp 1), so there the cost of the noise on the
      gradients is not paid back. Whether that is the one fixed layout draw or the start
      rings is what exp7_robustness varies; whether it is a [choice] (the noise's form,
      the filter, the ambient level per source, the homing rule) is what the
      sensitivity study varies: see the tables below.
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
      samples). The first half holds. The second half is contradicted: at 100 m, as at
      50 m (C5), noisy Q = 40 is slower than noiseless Q = 1 on every distribution. In
      the project's model noiseless Q = 1 reads the exact gradient every step, so the
      noisy filter could only win if averaging helped by itself; the sensitivity study
      separates the two (noise-free sound at Q = 40 beside noisy Q = 40 and noise-free
      Q = 1).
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
