# The default continuous agent: PPO on [steer, pedal] from the reward alone (no demonstrations), at the
# target budget of 2e6 env steps. It is ppo_rural_reverse_5hz.yaml, the best continuous config measured
# at that budget: a reverse curriculum of start states part-way through the pass, then a thinned oncoming
# flow, at a 5 Hz decision rate, with a cost of following closer than 1 s on the last two levels and the
# full task (docs/learning.md, "The target budget" and the sessions after it). Held out on the full task
# (200 episodes, seeds 3 000 000..), eight training seeds: 38.4 % success [0, 57] / 6.3 % collisions
# [1.5, 33.5]; benchmarks/learning.py on seeds 0-4 is in the README. The target (>= 90 % / <= 1 % within
# 2e6 steps) is NOT met: decisions (ppo_rural_meta.yaml) meet it from the reward alone, and
# ppo_rural_reverse.yaml reaches 74.4 % / 3.5 % on these actions with 3x the budget (at 10 Hz).
# The five-level config this file held before 2026-12-18 (it does not learn to pass) is ppo_rural_flat.yaml.
# Keys: `python train.py --help`.
extends: ppo_rural_reverse_5hz
