# PPO on the rural road with continuous [steer, pedal] actions, from the reward alone (no demonstrations),
# with a five-level curriculum and no reverse starts: the config named ppo_rural.yaml until 2026-12-18
# (docs/learning.md, sections 1-2: the runs "ppo_rural with ..." used it; benchmarks/reward_margin.py's
# default). The levers that helped most there (observation and return normalisation, termination
# penalties on the collision's footing, progress shaping, a start-state curriculum) do NOT make it learn
# to overtake within 2e6 steps: it learns to drive, to pass from a flying start, not to change lanes at
# speed. ppo_rural.yaml is now the continuous curriculum that does learn the task (ppo_rural_reverse_5hz.yaml).
# Keys: `python train.py --help`.
algo: ppo
env_id: overtake/Rural-v0
env_config:                     # overrides of configs/env/rural.yaml (the training reward; metrics ignore it)
  reward:
    K_speed: 0.3                  # (base 0.1) with 0.1 PPO learnt to crawl at 4 m/s
    K_collision: 100.0            # (base 10)
    K_offroad: 100.0              # (base 10) off-road as costly as a collision: at 10 it drove off instead
    K_lost_control: 100.0         # (base 10)
    K_oncoming: 0.2               # (base 0.05) above the speed gained in the empty oncoming lane (~0.1 /s)
    K_progress: 1.0               # potential-based progress shaping (envs/reward.py)
    progress_gamma: 0.995         # = algo_kwargs.gamma
total_timesteps: 2000000        # [env steps], summed over the environments (the target budget)
n_envs: 16
vec_env: batched
seed: 0
eval_seed: 1000000
eval_freq: 250000
eval_episodes: 40
checkpoint_freq: 500000
normalize_reward: true          # VecNormalize of the returns
normalize_observation: true     # and of the observations (heading error and yaw rate are small numbers)
curriculum:                     # start states closest to the goal first (reverse curriculum)
  levels:
    - {traffic.oncoming_density: 0.0, episode.start_in_passing_lane: 1.0, episode.initial_speed: [26.0, 30.0]}
    - {traffic.oncoming_density: 0.0, episode.start_in_passing_lane: 0.5}
    - {traffic.oncoming_density: 0.0}
    - {traffic.oncoming_density: 1.5}
    - {}
  advance_at: 0.5
  window: 200
  min_steps: 100000
pretrain:
  demo_steps: 0                 # no demonstrations
policy: MlpPolicy
policy_kwargs:
  net_arch: [128, 128]
  activation: tanh
  ortho_init: true
  log_std_init: null
  action_log_std: [-1.5, -1.0]  # steering std 0.22 (x 0.06 rad), pedal 0.37: steering noise drives it off the road
algo_kwargs:
  learning_rate: 3.0e-4
  n_steps: 256                  # per env: 4096 steps per update
  batch_size: 1024
  n_epochs: 5
  gamma: 0.995                  # ~20 s horizon at 10 Hz
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
lr_schedule: constant
device: cpu
progress_bar: true
stats_window: 100
