# PPO on the rural road with continuous [lane change, pedal] actions (action.type: lateral: a0 > 1/2 or < -1/2
# starts a change to the next lane left or right, which the lane controller steers; the pedal is the agent's),
# learnt from the reward alone: no demonstrations. The nearest thing to ppo_rural.yaml ([steer, pedal]) that
# learns the task: docs/learning.md, "Continuous pedal, lane commands". Keys: `python train.py --help`.
algo: ppo
env_id: overtake/Rural-v0
env_config:                     # overrides of configs/env/rural.yaml (the training reward; metrics ignore it)
  action:
    type: lateral                 # Box(-1, 1, (2,)): a0 > 1/2 one lane left, < -1/2 right, else keep; a1 pedal
                                  # (the rule-based agent on it: 93 % success, 0 % collisions, at 5 and 10 Hz)
  simulation:
    policy_frequency: 5           # [Hz] an action every 0.2 s
  reward:
    K_speed: 0.3                  # (base 0.1) speed is worth driving for
    K_collision: 300.0            # (base 10) as ppo_rural_meta
    K_offroad: 300.0              # (base 10) as costly as a collision
    K_lost_control: 300.0         # (base 10)
    K_oncoming: 0.2               # (base 0.05) above the speed gained in the empty oncoming lane (~0.1 /s)
    K_progress: 1.0               # potential-based progress shaping (envs/reward.py), γ below
    progress_gamma: 0.99          # = algo_kwargs.gamma
total_timesteps: 2000000        # [env steps] = actions, summed over the environments
n_envs: 16
vec_env: batched                # the batched env (needed by the curriculum)
seed: 0
eval_seed: 1000000
eval_freq: 200000
eval_episodes: 40
checkpoint_freq: 500000
normalize_reward: true          # VecNormalize of the returns
normalize_observation: true     # and of the observations
curriculum:                     # training levels, easiest first; validation and evaluation on the full task
  levels:
    - {traffic.oncoming_density: 0.0, episode.start_in_passing_lane: 1.0, episode.initial_speed: [26.0, 30.0]}
                                                    # a flying start in the passing lane: passing pays
    - {traffic.oncoming_density: 0.0, episode.start_in_passing_lane: 0.5}   # and going back
    - {traffic.oncoming_density: 0.0}                                        # pull out from behind
    - {traffic.oncoming_density: 1.5}                                        # judge gaps, half the traffic
    - {}                                                                     # the full task
  advance_at: 0.6
  window: 200
  min_steps: 50000
pretrain:
  demo_steps: 0                 # no demonstrations
policy: MlpPolicy
policy_kwargs:
  net_arch: [128, 128]
  activation: tanh
  ortho_init: true
  log_std_init: null
  action_log_std: [-1.2, -1.0]  # std 0.30 / 0.37: at first 4.8 % of the decisions start a lane change each way
  bounded_mean: true            # tanh on the mean: unbounded, it drifted to 8-13 (docs/learning.md)
algo_kwargs:
  learning_rate: 3.0e-4
  n_steps: 256                  # per env: 4096 actions per update
  batch_size: 1024
  n_epochs: 5
  gamma: 0.99                   # at 5 Hz: a 20 s horizon
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
lr_schedule: constant
device: cpu
progress_bar: true
stats_window: 100
