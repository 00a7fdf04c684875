# overtake_env: `make run` sets up and runs the main job; `make test` sets up and runs the tests.
PY := .venv/bin/python

.PHONY: setup run test test-slow test-all lint bench bench-learning validate clean

setup:
	@bash scripts/setup.sh

run: setup  ## the main job: train the default PPO agent (short budget), evaluate it beside the baseline and random
	$(PY) train.py --config configs/train/ppo_rural.yaml --name ppo_rural_default
	$(PY) -m agents.evaluate --agent runs/ppo_rural_default/model.zip \
		--agent runs/ppo_rural_default/cloned_model.zip --agent baseline --agent random \
		--episodes 50 --out runs/ppo_rural_default/eval
	@echo "Outputs: runs/ppo_rural_default/ (config.yaml, model.zip, best_model.zip, cloned_model.zip, checkpoints/, metrics.json, tb/ for tensorboard --logdir runs)"
	@echo "         runs/ppo_rural_default/eval/ (comparison.md; <agent>/episodes.csv, summary.json, plots/*.png)"
	@echo "Full-length training: $(PY) train.py --config configs/train/ppo_rural_long.yaml (2e5 demonstration + 8e5 RL steps)"

test: setup  ## the default test suite (slow tests excluded; `make test-slow` runs them)
	$(PY) -m pytest -q -m "not slow"

test-slow: setup
	$(PY) -m pytest -q -m slow

test-all: setup
	$(PY) -m pytest -q

lint: setup
	$(PY) -m ruff check .

bench: setup  ## the speed benchmarks, tables printed and JSON in benchmarks/results/
	$(PY) benchmarks/vehicle.py
	$(PY) benchmarks/traffic.py
	$(PY) benchmarks/env.py

bench-learning: setup  ## trains PPO for a fixed budget and evaluates it beside the baseline (long)
	$(PY) benchmarks/learning.py

validate: setup  ## DSTP vs full model on the ISO manoeuvres: docs/validation/report.md
	$(PY) -m overtake_env.validate --out docs/validation

clean:
	rm -rf runs .pytest_cache .ruff_cache
