# Smoke sweep: a 2 x 2 grid x 1 seed with tiny budgets (a few minutes on 2 cores; the tests use it).
# `python -m agents.sweep --smoke` (or --config smoke). Keys: `python -m agents.sweep --help`.
train_config: ppo_rural_bc
grid:
  env_config.reward.K_overtake: [0.5, 5.0]
  env_config.reward.K_goback: [0.0, 3.0]
seeds: [0]
train_overrides:
  total_timesteps: 2048
  n_envs: 1
  vec_env: dummy
  eval_freq: 0
  checkpoint_freq: 0
  env_config.episode.duration: 10.0      # [s] short episodes
  algo_kwargs.n_steps: 256
  algo_kwargs.batch_size: 64
  algo_kwargs.n_epochs: 1
  pretrain.demo_steps: 1000              # a tiny cloning (the default config records 200k steps)
  pretrain.epochs: 2
  pretrain.value_warmup: 0
eval_episodes: 3
eval_seed: 2000000
max_failures: 1
cpus_per_trial: 1
