# SAC on the rural road, continuous [steer, pedal]. Keys: `python train.py --help`.
algo: sac
env_id: overtake/Rural-v0
env_config: {}
total_timesteps: 100000
n_envs: 1                       # off-policy: one env, one gradient step per env step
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
  learning_rate: 3.0e-4
  buffer_size: 300000
  learning_starts: 5000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
