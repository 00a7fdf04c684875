# TD3 on the rural road, continuous [steer, pedal]. Keys: `python train.py --help`.
algo: td3
env_id: overtake/Rural-v0
env_config: {}
total_timesteps: 100000
n_envs: 1
vec_env: dummy
seed: 0
eval_seed: 1000000
eval_freq: 10000
eval_episodes: 5
checkpoint_freq: 25000
action_noise: 0.1               # Gaussian exploration noise std (action units)
policy_kwargs:
  net_arch: [256, 256]
  activation: relu
algo_kwargs:
  learning_rate: 1.0e-3
  buffer_size: 300000
  learning_starts: 5000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
