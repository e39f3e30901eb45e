# squeal_ros: `make test` and `make demo` work on a fresh clone.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin

# DDS never leaves this machine in tests, benchmarks, demos and CI.
# For a real multi-computer deployment set SUBNET (Jazzy's default) instead.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export RMW_IMPLEMENTATION := rmw_fastrtps_cpp
export MPLBACKEND := Agg

.PHONY: venv lint test demo bench clean

venv: $(VENV)/.installed

$(VENV)/.installed: requirements.txt setup.py setup.cfg pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet -r requirements.txt
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $@

# Lint and type checks first: a lint or type error fails `make test` (and so CI).
lint: venv
	$(BIN)/ruff check squeal_ros test bench
	$(BIN)/mypy

test: lint
	$(BIN)/python -m pytest -q test

demo: venv
	$(BIN)/squeal-demo

bench: venv
	@for script in bench/bench_*.py; do echo "== $$script"; $(BIN)/python $$script || exit 1; done

clean:
	rm -rf $(VENV) build install log *.egg-info
