# A wall between the nest and one cluster (issue 31): the paper scenario (config/scenarios/
# paper.yaml: 36 robots, 200 targets in two clusters 17 m from the nest, Rep-Att, a 50 m
# world, seed 1, cap 3000 s) with a 12 m wall, 0.2 m thick, across the way to the cluster at
# bearing 0 (x = 14 .. 20 m), 10 m from the nest.  Homing robots follow it round
# (controller.homing_avoidance: follow); with the paper's straight homing
# (--set controller.homing_avoidance=straight) they drive at the nest, meet the wall and
# pile up against it.  The wall blocks neither sight nor sound (world.obstacles_block_*).
#   repatt-sim --config config/scenarios/wall.yaml --json
#   repatt-swarm --scenario wall
world:
  obstacles:
    - {segment: [10.0, -6.0, 10.0, 6.0], thickness: 0.2}
controller:
  homing_avoidance: follow
run:
  seed: 1
  time_cap: 3000.0
