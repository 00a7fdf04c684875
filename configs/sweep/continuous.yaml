# A slice of the sensitivity study on the continuous agent: PPO with [steer, pedal] through the DSTP,
# from the reward alone (the reverse and thinned-traffic curriculum at 5 Hz, no demonstrations), at the
# target budget of 2e6 env steps per agent. K_overtake {1, 5} x K_goback {0, 1, 3} x 3 seeds = 18 agents,
# every one evaluated on the same 200 held-out episodes of the full task (seeds 2000000..2000199, as
# default.yaml). 52 min on this 2-core machine (two at a time). Results and reading: docs/sweep/README.md,
# "The continuous agents". `python -m agents.sweep --config continuous --report-dir docs/sweep/continuous`.
train_config: ppo_rural_reverse_5hz       # = ppo_rural.yaml before the twelfth session (K_overtake 1)
grid:
  env_config.reward.K_overtake: [1.0, 5.0]
  env_config.reward.K_goback: [0.0, 1.0, 3.0]
seeds: [0, 1, 2]
train_overrides:
  eval_freq: 0                           # no validation inside training: the sweep evaluates
  checkpoint_freq: 0
  progress_bar: false
eval_episodes: 200
eval_seed: 2000000
eval_model: final
max_failures: 1
cpus_per_trial: 1
metrics: [success, collision, collision_head_on, time_in_oncoming, went_back, pass_time, passes_per_km, mean_speed]
