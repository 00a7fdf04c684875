# PPO on the rural road with continuous [steer, pedal] actions, from the reward alone, with a reverse
# curriculum of start states part-way through the pass (episode.start_pass_progress) and then a thinned
# oncoming flow (traffic.oncoming_respawn_delay): one oncoming vehicle at tau 60, 30, 15, 5 s, then
# always, then two (the full task's count) at tau 60 ... 1 s, then the full task. A quarter of the envs
# replays earlier levels (curriculum.replay) and the oncoming vehicles that have passed the ego are not
# observed (observation.oncoming_behind: false): with them seen, every run but one stopped pulling out
# once one oncoming vehicle was always in sight (docs/learning.md, "Replayed levels, and the oncoming
# vehicle that has passed"). The levels before the full task run 20 s (empty road) and 30 s (oncoming
# traffic) episodes instead of 60 s: a level's 200-episode window fills two to three times as fast.
# The full task (the last level) adds a cost of following closer than 1 s (reward.K_headway 0.5), and
# the learning rate decays linearly to 0 (lr_schedule): every level before the full task trains as
# without the cost (bit for bit), so the cost cannot stop a run from learning to pull out, and on the
# full task it removes the tailgating behind most rear-ends. Before the restart below, five seeds (0-4)
# run straight, held out on the full task (200 episodes, 60 s) at 6e6 steps: 59.8 % success [0, 84.5] /
# 3.1 % collisions [0, 7.5]; the four seeds that reach the full task 61-84.5 % / 2-7.5 %, seed 4 stalled
# at one oncoming vehicle (level 8). Resumed at the last checkpoint before the full task: 59.4 % / 1.2 %. Without the
# cost 60.7 % / 7.1 %; with the constant rate and no cost (the config before) 50.4 % / 5.8 %; with the
# cost from the first level three seeds stop pulling out (31.9 % / 12.0 %) (docs/learning.md, "The
# headway cost on the full task only").
# With 60 s levels the same seeds scored 9.6 % / 50.7 % at 6e6 and 54 % / 12.9 % at 12e6 (docs/learning.md,
# "Shorter episodes on the curriculum's levels").
# A level not passed within 1e6 steps restarts from its start with a fresh stream (curriculum.restart_after):
# seed 4 stalled at level 8 (one oncoming vehicle, tau 5 s) for 4.8e6 steps without it, and with it passes
# that level 1.35e5 steps after the restart and scores 73 % / 2 % on the full task; seeds 0-3 never spend
# 1e6 steps on a level, so they train bit for bit as before (checked on seed 3). Five seeds at 6e6:
# 74.4 % success [61, 84.5] / 3.5 % collisions [2, 7.5] (docs/learning.md, "A restart for a stalled level").
# Other weights on the full task, branched from the same checkpoints (train.py --branch; K_goback 2 / 3,
# K_overtake 2, K_collision 300, K_ttc 1): one success-against-collisions trade-off, none better on both
# (docs/learning.md, "Reward weights on the full task from one start").
# The target (>= 90 % on the full task in <= 2e6 steps, 5 seeds) is not met.
# At 5 Hz and the target budget: ppo_rural_reverse_5hz.yaml (38.4 % / 6.3 % on eight seeds at 2e6), and ppo_rural.yaml (52.7 % / 6.2 %).
# Keys: `python train.py --help`.
algo: ppo
env_id: overtake/Rural-v0
env_config:                     # overrides of configs/env/rural.yaml (the training reward; metrics ignore it)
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
    progress_gamma: 0.995         # = algo_kwargs.gamma
total_timesteps: 6000000        # [env steps], summed over the environments (3x the target budget)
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
  min_steps: 50000
  restart_after: 1000000          # a level not passed in 1e6 steps: back to its start with a fresh stream (seed 4
                                  # stalled at level 8 without it; seeds 0-3 never spend 1e6 on a level)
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
lr_schedule: linear            # 3e-4 decaying to 0 at total_timesteps
device: cpu
progress_bar: true
stats_window: 100
