# snapshot of /work/exp12/configs/train/ppo_rural.yaml taken when the sweep started, its env_config resolved completely; every cell (and --resume) trains from it
env_config:
  scenario: rural
  vehicle: compact_ev
  vehicle_overrides: {}
  vehicle_model: dstp
  traffic_vehicles: null
  simulation:
    physics_frequency: 100
    traffic_frequency: 20
    policy_frequency: 5
  episode:
    duration: 60.0
    initial_speed:
    - 18.0
    - 24.0
    max_sideslip: 0.35
    max_heading_error: 1.57
    start_in_passing_lane: 0.0
    start_pass_progress:
    - 0.0
    - 0.0
    start_lateral:
    - 1.0
    - 1.0
  action:
    type: continuous
    steer_scale: 0.06
    target_speeds:
    - 15.0
    - 20.0
    - 25.0
    - 30.0
    lateral_time_constant: 0.8
    max_lateral_speed: 2.0
    heading_time_constant: 0.3
    max_lateral_accel: 4.0
    speed_gain: 0.5
    max_brake_pedal: 0.4
    pass_overspeed: 5.0
    follow_time_headway: 0.8
    follow_min_gap: 4.0
    follow_max_accel: 2.5
    follow_comfortable_decel: 3.0
    speed_horizon: 1.0
    pull_out_time: 1.6
    pull_out_gap: 6.0
    merge_gap_front: 3.0
    merge_gap_rear: 2.0
    merge_time_rear: 0.5
    abort_speed_drop: 4.0
  observation:
    vehicles_count: 8
    longitudinal_range: 400.0
    lateral_scale: 10.0
    speed_scale: 30.0
    relative_speed_scale: 60.0
    lane_features: true
    gap_scale: 30.0
    ttc_scale: 2.0
    oncoming_behind: false
  reward:
    K_overtake: 1.0
    K_goback: 1.0
    K_collision: 100.0
    K_offroad: 100.0
    K_lost_control: 100.0
    K_speed: 0.3
    K_oncoming: 0.2
    K_comfort: 0.05
    comfort_accel_threshold: 3.0
    comfort_jerk_threshold: 5.0
    overtake_margin: 5.0
    overtake_start_distance: 120.0
    K_progress: 1.0
    progress_distance: 60.0
    progress_pull_out: 1.0
    progress_go_back: 1.0
    progress_gamma: 0.99
    K_headway: 0.0
    headway_threshold: 1.0
    K_ttc: 0.0
    ttc_threshold: 3.0
  road:
    kind: rural
    lanes_forward: 1
    lanes_oncoming: 1
    lane_width: 3.5
    shoulder_width: 0.5
    speed_limit: 25.0
    segment_lengths:
    - 5000.0
    segment_curvatures:
    - 0.0
    origin:
    - 0.0
    - 0.0
    - 0.0
  traffic:
    max_acceleration: 3.0
    comfortable_deceleration: 5.0
    time_headway:
    - 1.5
    - 1.5
    min_gap: 5.0
    delta:
    - 3.5
    - 4.5
    acceleration_limit: 6.0
    politeness: 0.0
    lane_change_threshold: 0.2
    max_imposed_braking: 2.0
    keep_right_bias: 0.3
    lane_change_duration: 4.0
    lane_change_cooldown: 2.0
    lane_change_min_gap: 1.0
    overtaking_in_oncoming_lane: false
    overtake_sight_distance: 400.0
    car_size:
    - 4.5
    - 1.8
    truck_size:
    - 12.0
    - 2.5
    car_desired_speed:
    - 16.0
    - 22.0
    truck_desired_speed:
    - 15.0
    - 20.0
    oncoming_car_desired_speed:
    - 20.0
    - 25.0
    truck_fraction: 0.6
    oncoming_truck_fraction: 0.2
    density: 8.0
    oncoming_density: 3.0
    range_behind: 250.0
    range_ahead: 400.0
    spawn_margin: 10.0
    spawn_jitter: 60.0
    spawn_max_braking: 2.0
    max_spawns_per_step: 2
    oncoming_respawn_delay: 0.0
    ego_lane_overlap: 0.25
n_envs: 16
vec_env: batched
seed: 0
eval_seed: 1000000
eval_freq: 250000
eval_episodes: 40
checkpoint_freq: 500000
normalize_reward: true
normalize_observation: true
normalize_epsilon: 0.01
normalize_warmup_steps: 0
normalize_freeze_observation: false
curriculum:
  levels:
  - traffic.oncoming_density: 0.0
    episode.start_in_passing_lane: 1.0
    episode.initial_speed:
    - 26.0
    - 30.0
    episode.start_pass_progress:
    - 0.6
    - 0.9
    episode.duration: 20.0
  - traffic.oncoming_density: 0.0
    episode.start_in_passing_lane: 1.0
    episode.initial_speed:
    - 26.0
    - 30.0
    episode.start_pass_progress:
    - 0.2
    - 0.9
    episode.duration: 20.0
  - traffic.oncoming_density: 0.0
    episode.start_in_passing_lane: 1.0
    episode.initial_speed:
    - 26.0
    - 30.0
    episode.duration: 20.0
  - traffic.oncoming_density: 0.0
    episode.start_in_passing_lane: 0.5
    episode.duration: 20.0
  - traffic.oncoming_density: 0.0
    episode.duration: 20.0
  - traffic.oncoming_density: 0.9
    traffic.oncoming_respawn_delay: 60.0
    episode.duration: 30.0
  - traffic.oncoming_density: 0.9
    traffic.oncoming_respawn_delay: 30.0
    episode.duration: 30.0
  - traffic.oncoming_density: 0.9
    traffic.oncoming_respawn_delay: 15.0
    episode.duration: 30.0
  - traffic.oncoming_density: 0.9
    traffic.oncoming_respawn_delay: 5.0
    episode.duration: 30.0
  - traffic.oncoming_density: 0.9
    episode.duration: 30.0
  - traffic.oncoming_density: 3.0
    traffic.oncoming_respawn_delay: 60.0
    episode.duration: 30.0
  - traffic.oncoming_density: 3.0
    traffic.oncoming_respawn_delay: 30.0
    episode.duration: 30.0
  - traffic.oncoming_density: 3.0
    traffic.oncoming_respawn_delay: 15.0
    episode.duration: 30.0
  - traffic.oncoming_density: 3.0
    traffic.oncoming_respawn_delay: 5.0
    episode.duration: 30.0
  - traffic.oncoming_density: 3.0
    traffic.oncoming_respawn_delay: 2.0
    episode.duration: 30.0
    reward.K_headway: 0.5
  - traffic.oncoming_density: 3.0
    traffic.oncoming_respawn_delay: 1.0
    episode.duration: 30.0
    reward.K_headway: 0.5
  - reward.K_headway: 0.5
  advance_at: 0.5
  max_failures: 0.1
  window: 200
  min_steps: 25000
  demote_below: 0.0
  restart_after: 500000
  replay: 0.25
  replay_from: 0
action_noise: null
policy: MlpPolicy
policy_kwargs:
  net_arch:
  - 128
  - 128
  activation: tanh
  ortho_init: true
  log_std_init: null
  action_log_std:
  - -1.85
  - -1.35
  min_action_log_std: null
  bounded_mean: false
pretrain:
  demo_steps: 0
  demo_noise: 0.1
  demo_seed: 500000
  epochs: 30
  batch_size: 256
  learning_rate: 0.001
  value_warmup: 100000
  cache: true
  bc_weight: 0.0
  bc_decay_steps: 0
  bc_batches: 8
algo_kwargs:
  learning_rate: 0.0003
  n_steps: 256
  batch_size: 1024
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
lr_schedule: linear
device: cpu
progress_bar: true
stats_window: 100
algo: ppo
env_id: overtake/Rural-v0
total_timesteps: 2000000
extends: null
