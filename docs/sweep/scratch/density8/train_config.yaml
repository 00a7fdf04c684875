# snapshot of /work/main/configs/train/ppo_rural.yaml (commit a80698b), the config cells 004-009 trained with
# Default: PPO on the rural road with a SHORT budget (200k steps, about a minute on 2 cores; `make run`).
# The full-length run is ppo_rural_long.yaml (1e6 steps). Keys: `python train.py --help`.
algo: ppo
env_id: overtake/Rural-v0
env_config:                     # overrides of configs/env/rural.yaml (the training reward; metrics ignore it)
  reward:
    K_speed: 0.3                  # (base 0.1) with 0.1 PPO learnt to crawl at 4 m/s: speed was worth too little
    K_collision: 30.0             # (base 10) with K_speed 0.5 and 10, it learnt to drive fast into the leader
    K_overtake: 3.0               # (base 1)
total_timesteps: 200000         # [env steps] summed over the workers
n_envs: 16                      # environments stepped together
vec_env: batched                # batched | subproc (n_envs processes) | dummy; batched is ~5x faster here
seed: 0                         # training episodes use seeds 0, 1, 2, ...
eval_seed: 1000000              # held-out evaluation seeds 1000000 .. + eval_episodes - 1
eval_freq: 50000                # [env steps] between evaluations (best model kept)
eval_episodes: 10
checkpoint_freq: 100000         # [env steps]
normalize_reward: false
policy_kwargs:
  net_arch: [64, 64]
  activation: tanh
  log_std_init: -1.0              # std 0.37: less random steering (with 0.0: 11 % off-road after 1e6 steps)
algo_kwargs:
  learning_rate: 3.0e-4
  n_steps: 256                  # per env: 4096 steps per update with 16 envs
  batch_size: 512
  n_epochs: 10
  gamma: 0.995                  # ~20 s horizon: a pass takes several seconds
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
