# repatt_ros: `make run` and `make test` set everything up on a fresh machine.
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.setup-stamp

# DDS stays on loopback for everything started from here (a real robot opts in explicitly).
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_DOMAIN_ID ?= 42
export MPLBACKEND := Agg

.PHONY: setup run test bench experiments clean

setup: $(STAMP)

$(STAMP): requirements.txt requirements-ros.txt setup.py package.xml
	@command -v $(PYTHON) >/dev/null || { echo "need $(PYTHON) (Python 3.11) on PATH"; exit 1; }
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements.txt -r requirements-ros.txt
	$(BIN)/python -m pip install --quiet --no-deps -e .
	$(BIN)/python -c "import numba, rclpy, std_msgs.msg, pybullet, mcap" >/dev/null
	@touch $(STAMP)
	@echo "setup: $(VENV) ready"

# The main job: one fast-engine run of the paper scenario (36 robots, 200 targets,
# two clusters, Rep-Att, idealised communication, 50 m world), printing T90.
run: setup
	$(BIN)/repatt-sim --distribution two_clusters --variant rep_att --comm ideal --seed 1 \
		--snapshots 10,90,200 --out runs/latest

test: setup
	$(BIN)/python -m pytest -q test

bench: setup
	$(BIN)/python bench/engine.py

# Every experiment of SPEC section 6 at full size, results and reports under reports/NAME/.
EXPERIMENTS := exp1_idealised exp2_noise_queue exp3_realistic_sound exp4_large_world \
	exp5_source_localisation exp6_choices
experiments: setup
	@for e in $(EXPERIMENTS); do \
		$(BIN)/repatt-experiments run $$e && $(BIN)/repatt-experiments report $$e || exit 1; \
	done

clean:
	rm -rf $(VENV) runs .pytest_cache
