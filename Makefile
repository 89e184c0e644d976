# Two entry points: `make run` (the main job) and `make test`. Both set the workspace up first;
# every setup step is idempotent and skipped when already done.
SHELL := /bin/bash
.DEFAULT_GOAL := run
PYTHON ?= python3.11
VENV := .venv
ENV := source env.sh &&
PKG_SOURCES := $(shell find hrc_interfaces hrc_sim hrc_motion hrc_task_rl hrc_perception \
	-type f -not -path '*/__pycache__/*' -not -path '*/test/*' 2>/dev/null)

.PHONY: run test setup build lint bench evaluate clean apt requirements-lock

setup: apt $(VENV)/.requirements.stamp install/.build.stamp

# Build tools: cmake, make and g++ (the interface package compiles C type support).
apt:
	@missing=""; for t in cmake make g++; do command -v $$t >/dev/null || missing=1; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing build tools with apt"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq cmake make g++; \
	fi; \
	command -v $(PYTHON) >/dev/null || { echo "need $(PYTHON) on PATH"; exit 1; }

# torch goes first and exact: torch==2.13.0 is a local CPU build; anything that pulls torch
# unpinned before it would download a multi-GB CUDA build.
$(VENV)/.requirements.stamp: requirements.txt
	test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install -q --disable-pip-version-check "$$(grep '^torch==' requirements.txt)"
	$(VENV)/bin/pip install -q --disable-pip-version-check -r requirements.txt
	touch $@

install/.build.stamp: $(VENV)/.requirements.stamp $(PKG_SOURCES)
	$(ENV) colcon --log-base build/log build --symlink-install \
	  --event-handlers console_cohesion- status- summary+ \
	  --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$$VIRTUAL_ENV/bin/python"
	touch $@

build: setup

lint: setup
	$(ENV) ruff check .

# Two pytest workers (the 2-core budget); a module's tests stay together (tests/conftest.py).
test: setup lint
	$(ENV) python -m pytest -n 2 --dist loadgroup

run: setup
	$(ENV) python launch_scripts/hrc_bringup.py --demo

bench: setup
	$(ENV) python bench/ros_latency.py

# The paper's evaluation through the ROS graph (20 runs x 4 strategies x 2 human models; long).
evaluate: setup
	$(ENV) python launch_scripts/hrc_evaluate.py

# Re-resolve requirements.in into requirements.txt (pins only what pip itself installed: the ROS
# wheels carry inner egg-info entries that `pip freeze` would list but no index serves).
requirements-lock:
	$(VENV)/bin/pip install -q -r requirements.in
	{ echo "# Pinned resolution of requirements.in (every distribution pip installed into .venv)."; \
	  echo "# Regenerate: make requirements-lock. torch is installed first by the Makefile."; \
	  $(VENV)/bin/python launch_scripts/pip_pins.py; } > requirements.txt

clean:
	rm -rf build install log
