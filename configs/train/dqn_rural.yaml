# DQN on the rural road with the manoeuvre decisions (FOLLOW / PASS at 2 Hz), from the reward alone.
# It learnt less safely than PPO on the same interface (docs/learning.md, runs M10 / M11: validation
# 87.5-97.5 % success with 2.5-12.5 % collisions); ppo_rural_meta.yaml is the default. The 5 old
# meta-actions are `env_config.action.type: discrete`. Keys: `python train.py --help`.
algo: dqn
env_id: overtake/Rural-v0
env_config:
  action:
    type: manoeuvre
  simulation:
    policy_frequency: 2           # [Hz]
  reward:
    K_speed: 0.3
    K_collision: 100.0
    K_oncoming: 0.2
total_timesteps: 1000000
n_envs: 16
vec_env: batched
seed: 0
eval_seed: 1000000
eval_freq: 100000
eval_episodes: 40
checkpoint_freq: 250000
normalize_reward: false         # replayed transitions keep the reward they were stored with
normalize_observation: false
curriculum:
  levels:
    - {traffic.oncoming_density: 0.0, episode.start_in_passing_lane: 0.5}
    - {traffic.oncoming_density: 0.0}
    - {traffic.oncoming_density: 1.5}
    - {}
  advance_at: 0.6
  window: 200
  min_steps: 50000
pretrain:
  demo_steps: 0
policy: MlpPolicy
policy_kwargs:
  net_arch: [256, 256]
  activation: relu
algo_kwargs:
  learning_rate: 3.0e-4
  buffer_size: 300000
  learning_starts: 10000
  batch_size: 128
  gamma: 0.99
  train_freq: 4                   # every 4 vector steps (64 transitions) ...
  gradient_steps: 2               # ... two gradient steps
  target_update_interval: 1000
  exploration_fraction: 0.1
  exploration_final_eps: 0.02
lr_schedule: linear
device: cpu
progress_bar: true
stats_window: 100
