# The paper scenario of `make run` and repatt-swarm's default: SPEC.md's main setting,
# 36 robots, 200 targets in two clusters, Rep-Att, idealised communication (eq 1), Q = 1,
# a 50 m world, to T90 -- all of those are config/params.yaml's defaults -- with the seed
# and the time cap below.  A partial params file: any key of config/params.yaml may be set
# here; repatt-swarm --scenario NAME reads config/scenarios/NAME.yaml.
run:
  seed: 1                  # the run's seed (config/params.yaml: 0)
  time_cap: 3000.0         # s simulated (config/params.yaml: 5000)
