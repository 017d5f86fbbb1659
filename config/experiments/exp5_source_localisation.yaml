name: exp5_source_localisation
description: >
  SPEC 6.5. One robot in a 5 m x 3 m arena with a white-noise
  source at (-1.5, 0) m, starting at (0, 0) facing +x, 0.1 m/s, noisy sound,
  Q = 40, only the attraction behaviour (the source is the only emitter), 1000 s;
  Random Walk vs Rep-Att; proportion of time within distance bands of the source.
repetitions: 30
base_seed: 1005
time_cap: 1000
base:
  world.size: 5.0
  world.arena_height: 3.0
  world.robots: 1
  world.targets: 0
  world.nest_radius: 0.0
  world.start_mode: pose
  world.start_x: 0.0
  world.start_y: 0.0
  world.start_heading_deg: 0.0
  world.source_signal: attraction
  world.source_x: -1.5
  world.source_y: 0.0
  world.source_radius: 0.093
  robot.speed: 0.1
  signal.comm: noisy_sound
  signal.queue: 40
  run.band_edges: [0.5, 1.0, 2.0]
axes:
  algorithm:
    random_walk: {controller.variant: random_walk}
    rep_att: {controller.variant: selective_attraction}
reference: random_walk
metrics: [bands]
compare: [[rep_att, random_walk]]
