# The sensitivity study of overtaking-task.md: PPO agents trained over K_overtake x K_goback x seeds,
# every cell evaluated on the same 40 held-out episodes (seeds 2000000..2000039).
# 3 x 3 x 3 = 27 cells of 1M steps: ~40-55 min on this 2-core machine (two cells at a time, ~9k steps/s each).
# `python -m agents.sweep --config default [--resume] [--address ADDR]`; keys: `python -m agents.sweep --help`.
train_config: ppo_rural
grid:
  env_config.reward.K_overtake: [0.5, 2.0, 5.0]
  env_config.reward.K_goback: [0.0, 1.0, 3.0]
seeds: [0, 1, 2]
train_overrides:
  total_timesteps: 1000000               # [env steps] per cell
  vec_env: batched                       # the natively batched env: ~9k steps/s on one core (measured)
  n_envs: 64
  eval_freq: 0                           # no periodic evaluation inside training: the sweep evaluates
  checkpoint_freq: 0
  algo_kwargs.n_steps: 128               # 8192 steps per PPO update
  algo_kwargs.batch_size: 512
  algo_kwargs.n_epochs: 5
eval_episodes: 40
eval_seed: 2000000
eval_model: final
max_failures: 1
cpus_per_trial: 1
metrics: [success, went_back, collision, time_in_oncoming, offroad, passes_per_km, mean_speed, return]
