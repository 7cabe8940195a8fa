# Two commands on a fresh machine: `make demo` and `make test` (see README).
# Uses the active virtual environment if there is one, else creates .venv here.
PYTHON ?= python3
ifdef VIRTUAL_ENV
VENV := $(VIRTUAL_ENV)
else
VENV := $(CURDIR)/.venv
endif
BIN := $(VENV)/bin
STAMP := $(VENV)/.srbmpc_ros_installed

# Required on these machines for every rclpy process (no multicast off the host).
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export FASTRTPS_DEFAULT_PROFILES_FILE := $(CURDIR)/config/ros/fastdds_fast_discovery.xml
# Single-threaded BLAS: multithreaded BLAS multiplies the p99 of a control tick on 2 cores.
export OPENBLAS_NUM_THREADS := 1
export OMP_NUM_THREADS := 1
export MPLBACKEND := Agg

OUT ?= out

.PHONY: install demo demo-srb test test-all bench bench-hardware bench-stack lint clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(STAMP): $(BIN)/python setup.py
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[ros,dev]'
	touch $(STAMP)

install: $(STAMP)

# The main job: the ROS 2 node stack closed loop in PyBullet (headless, lock-step): a trot at
# 0.3 m/s, then stand; recorded (rosbag2, MCAP), plotted and summarized into $(OUT)/demo/.
demo: install
	$(BIN)/python -m srbmpc_ros.tools.demo_stack --record $(OUT)/demo --overwrite

# The paper's Sec. III-A scenarios in the single-rigid-body simulator (outputs in $(OUT)/).
demo-srb: install
	$(BIN)/python -m srbmpc_ros.tools.demo --out $(OUT)

test: install
	$(BIN)/python -m pytest -m 'not slow' --durations=15 test

test-all: install
	$(BIN)/python -m pytest test

bench: install
	mkdir -p $(OUT) && $(BIN)/srbmpc_bench --horizons 7 10 16 20 --json $(OUT)/bench.json

bench-hardware: install
	$(BIN)/srbmpc_bench_hardware

bench-stack: install
	mkdir -p $(OUT) && $(BIN)/srbmpc_bench_stack --json $(OUT)/bench_stack.json $(if $(BASELINE),--baseline $(BASELINE))

lint: install
	$(BIN)/python -m pip install --quiet ruff
	$(BIN)/ruff check srbmpc_ros test

clean:
	rm -rf build install log $(OUT) .pytest_cache
