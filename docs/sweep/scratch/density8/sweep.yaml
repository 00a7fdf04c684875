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
- 2
train_overrides:
  env_config.action.type: discrete
  env_config.simulation.policy_frequency: 1
  total_timesteps: 300000
  vec_env: batched
  n_envs: 64
  eval_freq: 0
  checkpoint_freq: 0
  algo_kwargs.n_steps: 64
  algo_kwargs.batch_size: 512
  algo_kwargs.n_epochs: 5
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
