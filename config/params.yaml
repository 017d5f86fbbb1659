# Rep-Att parameters: the one place every default lives.
#
# Values are SPEC.md's (paper Table I) and the defaults of every [choice].
# The schema (type, unit, allowed range) is in repatt_ros/core/params.py; a user
# file passed with --config overrides any subset of these keys, and
# `--set section.key=value` (or `--set key=value`) overrides single keys.  Named
# scenarios (partial files over these defaults) are in config/scenarios/: make run's
# paper scenario is config/scenarios/paper.yaml.
# Unknown keys, wrong types and out-of-range values are refused.

robot:
  radius: 0.177            # m, Kobuki disc
  speed: 0.605             # m/s, straight-line speed (0.1 in the single-robot experiment)
  turn_rate: 1.57          # rad/s, rotations in place; .inf turns in one control step [choice]
  control_rate: 40.0       # Hz, one control step = 1 / control_rate s

controller:
  variant: rep_att         # random_walk | repeller | selective_repulsion | selective_attraction | rep_att | global_detector
  p_base: 0.0025           # P_b, turn probability per control step
  gain_attract: 10.0       # G_a
  gain_repel: 10.0         # G_r
  combine: override        # override (Algorithm 1 literally) | multiply [choice]
  capacity: 5              # c_m, targets carried at most
  view_range: 3.0          # V_r, m (Global Detector: infinite)
  turn_mean_deg: 180.0     # mean of the random-turn angle, degrees
  turn_std_deg: 90.0       # standard deviation of the random-turn angle, degrees
  processing_time: 5.0     # T_p, s stationary per pick-up
  homing_rule: full_or_timeout   # full | full_or_empty_view | full_or_timeout [choice]
  homing_timeout: 60.0     # T, s of searching with a partial load and no target in view
  avoid_distance_max: 1.0  # m, avoidance drives U(0, this) straight
  avoid_spread_deg: 90.0   # degrees, escape heading = outward normal + U(-this, this) (0: exactly the normal)
  avoid_turn: normal       # normal (outward normal + U(-spread, spread)) | random_turn (heading + N(turn_mean, turn_std)) [choice]
  heading_tolerance: 0.01  # rad, heading error accepted before driving towards a target or the nest
  pickup_margin: 0.0       # m, a target is reached within robot.radius + this of the robot's centre (0: it touches
                           # the disc); the worlds grant the pick-up within the same reach [choice]
  homing_avoidance: straight  # straight (the paper's: a bump is avoided as in any state, then straight home) |
                           # follow (Bug-style: follow the obstacle until the nest bearing is free again) [choice]

signal:
  comm: ideal              # ideal (eq 1) | sound (eq 4) | noisy_sound (eq 4 + 5)
  c_max: 15.0              # m, range of the signals (eq 1, and eq 4 in the literal model)
  a0: 140.5193             # A0 of eq 4, intensity units
  alpha: 0.1193            # alpha of eq 4, 1/m
  ambient: 48.1824         # Ae of eq 4, intensity units
  noise_std: 0.06          # the 0.06 of eq 5, read as noise_kind says
  noise_kind: std          # std (1 - N(0, noise_std)) | bound (1 - U(-noise_std, noise_std)) [choice]
  sound_model: literal     # literal (ambient per source, cut at c_max) | physical (ambient once, no cut-off, noise on the total) [choice]
  queue: 1                 # Q, readings averaged per gradient (Q = 1 is eq 3)
  filter: block            # block (non-overlapping queues) | sliding | adjacent (last Q vs the Q before, every step) [choice]
  filter_restart: search   # search (queues restart on entering searching) | search_and_turn (also when each random turn ends) [choice]

world:
  size: 50.0               # m, side of the square arena (50 or 100 in the paper)
  nest_radius: 0.5         # m [choice]
  robots: 36               # N_R
  targets: 200             # N_T
  distribution: two_clusters   # one_cluster | two_clusters | four_clusters | uniform | half_cluster
  redraw_layout: false     # true: draw a fresh layout per run from the run seed
  start_spacing: 0.45      # m, spacing of the start rings around the nest
  cluster_radius: 3.0      # m, radius of a target cluster [choice]
  cluster_distance: 17.0   # m, distance of the cluster centres from the nest [choice]
  uniform_margin: 2.0      # m, uniform targets keep this clear of the nest and the walls [choice]
  layout_seed: 1906070300  # seed of the committed world files (sim_world/worlds/)
  arena_height: 0.0        # m, the arena's extent in y; 0 keeps it square (size x size)
  start_mode: rings        # rings (around the nest) | annulus (uniform in the start annulus) | uniform (over the arena) | pose (at start_x, start_y);
                           # rings, annulus, uniform: random headings; annulus, uniform: no two robots overlap
  start_inner_radius: 0.8  # m, start_mode: annulus, robot centres at least this far from the nest centre
  start_outer_radius: 4.0  # m, start_mode: annulus, and at most this far
  start_x: 0.0             # m, start pose for start_mode: pose
  start_y: 0.0             # m
  start_heading_deg: 0.0   # degrees, counter-clockwise from +x
  source_signal: none      # none | repulsion | attraction: one static speaker (single-robot experiment)
  source_x: -1.5           # m, static speaker position
  source_y: 0.0            # m
  source_radius: 0.093     # m, the speaker set-up as an obstacle disc (touches a robot at 0.27 m centre-to-centre)
  target_claims: false     # the Global Detector's reading [choice]: false, every robot sees the nearest remaining target
                           # (SPEC); true, robots in index order each claim the nearest target they see, hidden from the
                           # robots after them that step (a robot processing or full claims none); other variants ignore it
  obstacles: []            # walls and boxes in the arena (m, world frame), e.g. [{box: [x0, y0, x1, y1]},
                           # {segment: [x0, y0, x1, y1], thickness: T}, {disc: [x, y, r]}]; [] is the paper's arena
  obstacles_block_sight: false  # true: an obstacle hides the targets behind it from a robot [choice]
  obstacles_block_sound: false  # true: an obstacle stops the signals between speaker and microphone [choice]

# The pybullet world only (sim_world/bullet/world.py); the fast engine moves kinematically.
bullet:
  accel_limit: 3.0         # m/s^2, the base's velocity smoother: a commanded linear speed is reached at
                           # most this fast (traction is ~9.8 m/s^2 at friction 1; a step change from
                           # a rotation to full speed would spend it all and leave the yaw overshooting)

run:
  seed: 0                  # every random draw of a run comes from this seed
  time_cap: 5000.0         # s simulated; runs short of the goal by then are censored
  goal_fraction: 0.9       # T90: fraction of targets delivered that ends a run
  band_edges: [0.5, 1.0, 2.0]  # m, distance bands from the static source whose time fractions are measured
  idealized_form: per_trip # eq 6: per_trip (hops counted on every trip) | printed (as printed: once) [choice]

# The tools' own defaults, not a run's parameters (left out of the experiments' config
# hashes); write their keys with the section (a bare `seed` is run.seed).
display:                   # colours of the controller states in snapshots and ROS markers, #rrggbb
  color_searching: "#ffffff"   # white (drawn with a black edge)
  color_acquiring: "#1f77b4"   # matplotlib tab:blue
  color_homing: "#2ca02c"      # matplotlib tab:green
  color_avoiding: "#999999"    # grey 0.6
