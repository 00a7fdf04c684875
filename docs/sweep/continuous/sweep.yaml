# resolved sweep config (source: /work/exp12/configs/sweep/continuous.yaml; train config: /work/exp12/configs/train/ppo_rural.yaml)
train_config: ppo_rural
grid:
  env_config.reward.K_overtake:
  - 1.0
  - 5.0
  env_config.reward.K_goback:
  - 0.0
  - 1.0
  - 3.0
seeds:
- 0
- 1
- 2
train_overrides:
  eval_freq: 0
  checkpoint_freq: 0
  progress_bar: false
eval_episodes: 200
eval_seed: 2000000
eval_model: final
max_failures: 1
cpus_per_trial: 1.0
metrics:
- success
- collision
- collision_head_on
- time_in_oncoming
- went_back
- pass_time
- passes_per_km
- mean_speed
