# Default: PPO on the rural road with a SHORT budget (a few minutes on 2 cores; `make run`).
# The full-length run is ppo_rural_long.yaml (1e6 steps). Keys: `python train.py --help`.
algo: ppo
env_id: overtake/Rural-v0
env_config: {}                  # overrides of configs/env/rural.yaml, e.g. {reward: {K_overtake: 2.0}}
total_timesteps: 40000          # [env steps] summed over the workers
n_envs: 2                       # SubprocVecEnv workers (one per core)
vec_env: subproc                # subproc | dummy | batched (when overtake_env.envs.vector exists)
seed: 0                         # training episodes use seeds 0, 1, 2, ...
eval_seed: 1000000              # held-out evaluation seeds 1000000 .. + eval_episodes - 1
eval_freq: 10000                # [env steps] between evaluations (best model kept)
eval_episodes: 5
checkpoint_freq: 20000          # [env steps]
normalize_reward: false
policy_kwargs:
  net_arch: [64, 64]
  activation: tanh
algo_kwargs:
  learning_rate: 3.0e-4
  n_steps: 1024                 # per env: 2048 steps per update with 2 envs
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
