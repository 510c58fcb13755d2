# ecolc — the two commands of the README:
#   make demo   set up (if needed) and run the shipped default scenario end to end
#   make test   set up (if needed) and run the whole test suite
#   make lint   the linter (ruff.toml), which CI runs before the tests
SHELL := /bin/bash
.DEFAULT_GOAL := help
ENV := source tools/env.sh &&
SCENARIO ?= scenarios/default.yaml
CONTROLLER ?= auto
PYTEST_ARGS ?=

.PHONY: help setup demo test lint reproduce bench lock clean test-native

help:
	@echo "make demo    set up and run the default scenario (bag + summary under runs/)"
	@echo "make test    set up and run the test suite"
	@echo "make lint    run the linter (ruff, configured in ruff.toml)"
	@echo "make reproduce [QUICK=1]  the paper's results into results/ (REPORT.md, JSON, PNG)"
	@echo "make bench   run the benchmark scripts (numbers printed)"
	@echo "make setup   only set up .venv and build ros2_ws"

setup:
	@tools/setup.sh

demo: setup
	@$(ENV) python -m ecolc_system.demo --scenario $(SCENARIO) --controller $(CONTROLLER)

test: setup
	@$(ENV) python -m pytest tests $(PYTEST_ARGS)

# Defects only (pyflakes, pycodestyle's statement errors, bugbear; ruff.toml), no formatting.
lint: setup
	@$(ENV) ruff check --no-cache .

# The paper's numerical results into results/ (JSON, PNG, REPORT.md): the studies of experiments/*.yaml
# that `python -m ecolc_eval.reproduce --list` marks "make reproduce"; QUICK=1: 3 seeds, coarse sweeps.
# One study: python -m ecolc_eval.reproduce --only NAME (the long calibration and oracle studies too).
reproduce: setup
	@$(ENV) python -m ecolc_eval.reproduce $(if $(QUICK),--quick,)

bench: setup
	@$(ENV) for b in bench/bench_*.py; do echo "== $$b"; python $$b || exit 1; done

# Re-pin requirements.lock from requirements.in in a scratch venv.
lock:
	rm -rf /tmp/ecolc-lock && python3 -m venv /tmp/ecolc-lock
	/tmp/ecolc-lock/bin/pip install -q -r requirements.in
	/tmp/ecolc-lock/bin/pip freeze | grep -v '^-e' > requirements.lock

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log .venv/.ecolc-stamps/colcon

# Inside the Docker image (native ROS install, no .venv): run the tests directly.
test-native:
	@source /opt/ros/jazzy/setup.bash && source ros2_ws/install/setup.bash && python3 -m pytest tests $(PYTEST_ARGS)
