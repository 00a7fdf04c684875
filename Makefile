# overtake_env: `make run` sets up and runs the main job; `make test` sets up and runs the tests.
PY := .venv/bin/python

.PHONY: setup run test test-slow test-all lint bench bench-learning validate clean

setup:
	@bash scripts/setup.sh

run: setup  ## the main job: train the default agent from the reward alone, evaluate it beside the baseline and random
	$(PY) train.py --config configs/train/ppo_rural_meta.yaml --name ppo_rural_meta_default --overwrite
	$(PY) -m agents.evaluate --agent runs/ppo_rural_meta_default/model.zip --agent baseline --agent random \
		--set action.type=manoeuvre --set simulation.policy_frequency=2 --episodes 100 --out runs/ppo_rural_meta_default/eval
	@echo "Outputs: runs/ppo_rural_meta_default/ (config.yaml, model.zip, best_model.zip, learning_curve.png, diagnostics.png, logs/ for tensorboard --logdir runs, metrics.json)"
	@echo "         runs/ppo_rural_meta_default/eval/ (comparison.md; <agent>/episodes.csv, summary.json, plots/*.png)"
	@echo "Continuous steering: $(PY) train.py --config configs/train/ppo_rural.yaml (from scratch) or ppo_rural_bc.yaml (from a clone)"

test: setup  ## the default test suite on both cores (pytest-xdist; slow tests excluded: `make test-slow` runs them)
	$(PY) -m pytest -q -m "not slow" -n 2

test-slow: setup
	$(PY) -m pytest -q -m slow

test-all: setup
	$(PY) -m pytest -q

lint: setup  ## ruff and mypy (the typing test of make test runs the same mypy)
	$(PY) -m ruff check .
	$(PY) -m mypy

bench: setup  ## the speed benchmarks, tables printed and JSON in benchmarks/results/
	$(PY) benchmarks/vehicle.py
	$(PY) benchmarks/traffic.py
	$(PY) benchmarks/env.py

bench-learning: setup  ## 5 seeds of each default train config on 200 held-out episodes (hours)
	$(PY) benchmarks/learning.py

validate: setup  ## DSTP vs full model on the ISO manoeuvres: docs/validation/report.md
	$(PY) -m overtake_env.validate --out docs/validation

clean:
	rm -rf runs .pytest_cache .ruff_cache
