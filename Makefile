# The two commands of the README: `make demo` and `make test`. Both set everything up first.
SHELL := /bin/bash
VENV := .venv
PY := $(VENV)/bin/python
export OMP_NUM_THREADS ?= 1
export OPENBLAS_NUM_THREADS ?= 1

.PHONY: setup demo test lint bench bench-quick clean

setup:
	@bash scripts/bootstrap.sh

demo: setup
	@$(PY) scripts/demo.py

test: setup
	@$(PY) -m ruff check traj_gen test scripts bench
	@$(PY) -m pytest

bench: setup
	@$(PY) -m bench.run

bench-quick: setup
	@$(PY) -m bench.run --quick

lint: setup
	@$(PY) -m ruff check traj_gen test scripts bench

clean:
	rm -rf build $(VENV)
