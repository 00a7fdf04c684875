# PPO on the rural road with manoeuvre-level decisions (action.type: manoeuvre: FOLLOW / PASS at 2 Hz,
# executed by IDM / flying-start / merge controllers through the DSTP), learnt from the reward alone: no
# demonstrations. docs/learning.md says what each setting did. Keys: `python train.py --help`.
algo: ppo
env_id: overtake/Rural-v0
env_config:                     # overrides of configs/env/rural.yaml (the training reward; metrics ignore it)
  action:
    type: manoeuvre               # Discrete(2): 0 FOLLOW, 1 PASS (the rule-based agent on it: ~95 % success, 0 % collisions)
  simulation:
    policy_frequency: 2           # [Hz] a decision every 0.5 s (10 Hz: 120 -> 600 decisions per episode)
  reward:
    K_speed: 0.3                  # (base 0.1) speed is worth driving for
    K_collision: 300.0            # (base 10) with 100: 1.5 % collisions on 200 held-out episodes, with 300: 0 %
    K_oncoming: 0.2               # (base 0.05) above the speed gained in the empty oncoming lane (~0.1 /s):
                                  # with 0.05 the agents stayed out after passing
    K_progress: 1.0               # potential-based progress shaping (envs/reward.py), γ below
    progress_gamma: 0.99          # = algo_kwargs.gamma (the shaping leaves the optimal policy unchanged)
total_timesteps: 1000000        # [env steps] = decisions, summed over the environments
n_envs: 16
vec_env: batched                # the batched env (needed by the curriculum)
seed: 0                         # training episodes use seeds 0, 1, 2, ...
eval_seed: 1000000              # validation seeds 1000000 .. + eval_episodes - 1 (best_model.zip)
eval_freq: 100000               # [env steps] between validations (learning_curve.csv / .png)
eval_episodes: 40
checkpoint_freq: 250000         # [env steps]
normalize_reward: true          # VecNormalize of the returns (K_collision dominates their scale)
normalize_observation: false
curriculum:                     # training levels, easiest first; validation and evaluation on the full task
  levels:
    - {traffic.oncoming_density: 0.0, episode.start_in_passing_lane: 0.5}   # learn that passing pays
    - {traffic.oncoming_density: 0.0}                                        # pull out from behind
    - {traffic.oncoming_density: 1.5}                                        # judge gaps, half the traffic
    - {}                                                                     # the full task
  advance_at: 0.6               # next level at 60 % success over the last `window` training episodes
  window: 200
  min_steps: 50000              # [env steps] on a level at least
pretrain:
  demo_steps: 0                 # no demonstrations
policy: MlpPolicy
policy_kwargs:
  net_arch: [64, 64]
  activation: tanh
  ortho_init: true
  log_std_init: null
  action_log_std: null
algo_kwargs:
  learning_rate: 3.0e-4
  n_steps: 128                  # per env: 2048 decisions per update
  batch_size: 512
  n_epochs: 10
  gamma: 0.99                   # at 2 Hz: a 50 s horizon
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.01
lr_schedule: constant
device: cpu
progress_bar: true
stats_window: 100
