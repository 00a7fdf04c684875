# DQN on the rural road with the 5 discrete meta-actions (LANE_LEFT, IDLE, LANE_RIGHT, FASTER, SLOWER).
# Keys: `python train.py --help`.
algo: dqn
env_id: overtake/Rural-v0
env_config:
  action: {type: discrete}
total_timesteps: 100000
n_envs: 1
vec_env: dummy
seed: 0
eval_seed: 1000000
eval_freq: 10000
eval_episodes: 5
checkpoint_freq: 25000
policy_kwargs:
  net_arch: [256, 256]
  activation: relu
algo_kwargs:
  learning_rate: 5.0e-4
  buffer_size: 100000
  learning_starts: 2000
  batch_size: 64
  gamma: 0.99
  train_freq: 4
  gradient_steps: 1
  target_update_interval: 1000
  exploration_fraction: 0.3
  exploration_final_eps: 0.05
