# ppo_rural_reverse.yaml at a 5 Hz decision rate and the target budget (2e6 env steps): the same
# curriculum, reward and network, with every setting that is a time in steps rescaled to keep its
# meaning in seconds: gamma 0.99 (= 0.995 per 0.1 s, a 20 s horizon), curriculum.min_steps 25 000 and
# restart_after 5e5 (half), and the action noise std / sqrt(2) (a noise sample is held twice as long).
# The rule-based driver on these actions at 5 Hz: 95 % success, 0 % collisions (200 held-out episodes;
# at 10 Hz 95.5 %, at 2 Hz 94 %). The first oncoming vehicle (level 5) is passed within 8-17e4 steps
# instead of 3.2-7.7e5 at 10 Hz, and three seeds of five reach the full task before 2e6 steps (at
# 10 Hz none). Five seeds at 2e6, held out on the full task (200 episodes, seeds 3 000 000..):
# 37.8 % success [0, 58.5] / 18.8 % collisions [2, 54.5]; seeds 0, 1: 58.5 % / 2 %, 50.5 % / 2 %;
# seed 3 stalls at its first pull-out from its own lane (level 4). Twice the budget (seeds 0, 1): 44-45 %.
# docs/learning.md, "The target budget: ... the decision rate (ninth session)". The target (>= 90 % /
# <= 1 % in <= 2e6 steps, 5 seeds) is not met. Keys: `python train.py --help`.
algo: ppo
env_id: overtake/Rural-v0
env_config:                     # overrides of configs/env/rural.yaml (the training reward; metrics ignore it)
  simulation:
    policy_frequency: 5           # [Hz] an action every 0.2 s (10 in ppo_rural_reverse.yaml)
  observation:
    oncoming_behind: false        # an oncoming vehicle that has met the ego is not seen (it moves away)
  reward:
    K_speed: 0.3                  # (base 0.1) with 0.1 PPO learnt to crawl at 4 m/s
    K_collision: 100.0            # (base 10)
    K_offroad: 100.0              # (base 10) off-road as costly as a collision: at 10 it drove off instead
    K_lost_control: 100.0         # (base 10)
    K_oncoming: 0.2               # (base 0.05) above the speed gained in the empty oncoming lane (~0.1 /s)
    K_progress: 1.0               # potential-based progress shaping (envs/reward.py)
    progress_pull_out: 1.0        # lateral terms of the potential: pulling out behind a vehicle to pass
    progress_go_back: 1.0         # ... and going back after a pass
    progress_gamma: 0.99          # = algo_kwargs.gamma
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
normalize_epsilon: 0.01         # a feature that never varied (no oncoming traffic yet) is amplified at most x10, not x1e4
curriculum:                     # starts part-way through a pass first, then a thinned oncoming flow
  levels:                       # (oncoming 0.9 veh/km = 1 vehicle, 3.0 = 2: densities are counts)
    # episode.duration: 20 s on the empty road and 30 s with oncoming traffic (the full task: 60 s).
    # With 60 s everywhere a level's 200-episode window took 1.2e5 steps at least, and the runs
    # reached the full task after 6-12e6 steps (seed 2 never); with these, after 2.5-3.5e6.
    - {traffic.oncoming_density: 0.0, episode.start_in_passing_lane: 1.0, episode.initial_speed: [26.0, 30.0], episode.start_pass_progress: [0.6, 0.9], episode.duration: 20.0}
    - {traffic.oncoming_density: 0.0, episode.start_in_passing_lane: 1.0, episode.initial_speed: [26.0, 30.0], episode.start_pass_progress: [0.2, 0.9], episode.duration: 20.0}
    - {traffic.oncoming_density: 0.0, episode.start_in_passing_lane: 1.0, episode.initial_speed: [26.0, 30.0], episode.duration: 20.0}
    - {traffic.oncoming_density: 0.0, episode.start_in_passing_lane: 0.5, episode.duration: 20.0}
    - {traffic.oncoming_density: 0.0, episode.duration: 20.0}
    - {traffic.oncoming_density: 0.9, traffic.oncoming_respawn_delay: 60.0, episode.duration: 30.0}
    - {traffic.oncoming_density: 0.9, traffic.oncoming_respawn_delay: 30.0, episode.duration: 30.0}
    - {traffic.oncoming_density: 0.9, traffic.oncoming_respawn_delay: 15.0, episode.duration: 30.0}
    - {traffic.oncoming_density: 0.9, traffic.oncoming_respawn_delay: 5.0, episode.duration: 30.0}
    - {traffic.oncoming_density: 0.9, episode.duration: 30.0}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 60.0, episode.duration: 30.0}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 30.0, episode.duration: 30.0}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 15.0, episode.duration: 30.0}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 5.0, episode.duration: 30.0}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 2.0, episode.duration: 30.0}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 1.0, episode.duration: 30.0}
    - {reward.K_headway: 0.5}     # the full task, with a cost of following closer than headway_threshold (1 s)
  advance_at: 0.5
  max_failures: 0.1               # and at most 10 % of a level's episodes failed (0.3 from the start: seeds 0, 3 at 0 %)
  window: 200
  min_steps: 25000               # (50 000 at 10 Hz)
  restart_after: 500000          # a level not passed in 5e5 steps: back to its start with a fresh stream
  replay: 0.25                    # 4 of the 16 envs on an earlier level (drawn uniformly), against forgetting
  replay_from: 0
pretrain:
  demo_steps: 0                 # no demonstrations
policy: MlpPolicy
policy_kwargs:
  net_arch: [128, 128]
  activation: tanh
  ortho_init: true
  log_std_init: null
  action_log_std: [-1.85, -1.35]  # ppo_rural_reverse's std / sqrt(2): steering 0.16 (x 0.06 rad), pedal 0.26
algo_kwargs:
  learning_rate: 3.0e-4
  n_steps: 256                  # per env: 4096 steps per update
  batch_size: 1024
  n_epochs: 5
  gamma: 0.99                   # ~20 s horizon at 5 Hz
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
lr_schedule: linear            # 3e-4 decaying to 0 at total_timesteps
device: cpu
progress_bar: true
stats_window: 100
