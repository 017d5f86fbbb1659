# repatt_ros: `make run` and `make test` set everything up on a fresh machine.
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.setup-stamp

# DDS stays on loopback for everything started from here (a real robot opts in explicitly).
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_DOMAIN_ID ?= 42
export MPLBACKEND := Agg

.PHONY: setup run run-fast test test-core bench experiments experiments-ros clean

setup: $(STAMP)

$(STAMP): requirements.txt requirements-ros.txt requirements-dev.txt setup.py setup.cfg package.xml
	@command -v $(PYTHON) >/dev/null || { echo "need $(PYTHON) (Python 3.11) on PATH"; exit 1; }
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements.txt -r requirements-ros.txt -r requirements-dev.txt
	$(BIN)/python -m pip install --quiet --no-deps -e .
	$(BIN)/python -c "import numba, rclpy, std_msgs.msg, pybullet, mcap, catkin_pkg, ament_flake8, ament_pep257" >/dev/null
	@test -x $(BIN)/colcon || { echo "setup: colcon missing from $(BIN)"; exit 1; }
	$(BIN)/python -m sim_world.warm_kernels
	@touch $(STAMP)
	@echo "setup: $(VENV) ready"

# The main job: the paper scenario (config/scenarios/paper.yaml: 36 robots, 200 targets,
# two clusters, Rep-Att, idealised communication, 50 m world, seed 1, cap 3000 s) on the
# ROS 2 stack: the pybullet world node and 36 lockstep controller nodes composed in one
# process, their messages on the in-process bus (repatt_ros/ros/wire/local_bus.py; DDS stays on
# loopback for any outside listener), to T90 (the wall time it takes: docs/performance.md),
# writing runs/latest/run.mcap, summary.json and snapshot.png.
run: setup
	$(BIN)/repatt-swarm --scenario paper --out runs/latest

# The same scenario in the fast headless engine (a second), with snapshots at 10, 90, 200 s.
run-fast: setup
	$(BIN)/repatt-sim --distribution two_clusters --variant rep_att --comm ideal --seed 1 \
		--snapshots 10,90,200 --out runs/latest-fast

test: setup
	$(BIN)/python -m pytest -q test

# The controller core and the tools that need no ROS (test/core, marker core): under a minute.
test-core: setup
	$(BIN)/python -m pytest -q -m core test

bench: setup
	$(BIN)/python bench/engine.py
	$(BIN)/python bench/scale.py
	$(BIN)/python bench/ros_swarm.py

# Every experiment of SPEC section 6 at full size, results and reports under reports/NAME/,
# then reports/REPRODUCTION.md from their tables.  It first says, per experiment, how many
# runs are to do (`repatt-experiments plan`): with the committed tables complete it runs
# nothing and only rewrites the reports; to rerun one from empty, remove its
# reports/NAME/results.csv (or give `repatt-experiments run NAME --out DIR` a new folder).
EXPERIMENTS := exp1_idealised exp2_noise_queue exp3_realistic_sound exp4_large_world \
	exp5_source_localisation sens_choices exp7_robustness sens_q1 sens_gd precision
experiments: setup
	@echo "make experiments: the runs to do (complete tables: only the reports are rewritten)"
	@for e in $(EXPERIMENTS); do $(BIN)/repatt-experiments plan $$e || exit 1; done
	@for e in $(EXPERIMENTS); do \
		$(BIN)/repatt-experiments run $$e && $(BIN)/repatt-experiments report $$e || exit 1; \
	done
	$(BIN)/repatt-experiments reproduce

# The experiments on the ROS 2 + pybullet stack (about 1.5 h of both cores here): experiment 5,
# the platforms' agreement, the C5 cells on both platforms (docs/experiments.md).
experiments-ros: setup
	$(BIN)/python scripts/exp5_ros.py
	$(BIN)/python scripts/agreement.py
	$(BIN)/repatt-experiments run c5_platforms && $(BIN)/repatt-experiments report c5_platforms

clean:
	rm -rf $(VENV) runs .pytest_cache
