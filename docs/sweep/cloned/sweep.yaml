# resolved sweep config (source: /work/main/configs/sweep/default.yaml; train config: /work/main/configs/train/ppo_rural.yaml)
train_config: ppo_rural
grid:
  env_config.reward.K_overtake:
  - 0.5
  - 2.0
  - 5.0
  env_config.reward.K_goback:
  - 0.0
  - 1.0
  - 3.0
seeds:
- 0
- 1
train_overrides:
  total_timesteps: 500000
  eval_freq: 0
  checkpoint_freq: 0
  progress_bar: false
eval_episodes: 100
eval_seed: 2000000
eval_model: final
max_failures: 1
cpus_per_trial: 1.0
metrics:
- success
- went_back
- collision
- time_in_oncoming
- collision_head_on
- passes_per_km
- mean_speed
- return
