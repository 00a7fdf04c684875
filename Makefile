# overtake_env: `make run` sets up and runs the main job; `make test` sets up and runs the tests.
PY := .venv/bin/python

.PHONY: setup run test test-slow test-all lint bench validate clean

setup:
	@bash scripts/setup.sh

run: setup  ## the main job on its default config
	$(PY) -m overtake_env.demo

test: setup  ## the default test suite (slow tests excluded; `make test-slow` runs them)
	$(PY) -m pytest -q -m "not slow"

test-slow: setup
	$(PY) -m pytest -q -m slow

test-all: setup
	$(PY) -m pytest -q

lint: setup
	$(PY) -m ruff check .

bench: setup  ## every benchmark, tables printed and JSON in benchmarks/results/
	$(PY) benchmarks/vehicle.py

clean:
	rm -rf runs .pytest_cache .ruff_cache
