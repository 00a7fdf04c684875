# Every key of a train config with its value: each file of configs/train/ extends this one (implicitly,
# `extends: base`) and says only what it changes; the code holds no second default. A train config
# must name `algo`, `env_id` and `total_timesteps` itself. Keys and ranges: `python train.py --help`.
env_config: {}                          # overrides of configs/env/<scenario>.yaml, given to gymnasium.make
n_envs: 2                               # parallel training environments
vec_env: subproc                        # subproc (SubprocVecEnv), dummy (DummyVecEnv) or batched (the batched vector env)
seed: 0                                 # seed of the model and of the training episodes (seeds 0, 1, 2, ...)
eval_seed: 1000000                      # first validation seed (held out from training)
eval_freq: 10000                        # [env steps] between validations (0: never)
eval_episodes: 10                       # validation episodes per validation
checkpoint_freq: 25000                  # [env steps] between checkpoints (0: never)
normalize_reward: false                 # VecNormalize the reward (scaled by a running return std)
normalize_observation: false            # VecNormalize the observation (saved with the model, applied by agents.evaluate)
normalize_epsilon: 1.0e-8                # VecNormalize's ε in x / sqrt(var + ε) (SB3's default)
normalize_warmup_steps: 0               # [env steps] of random actions on the full task that set the observation statistics before training (0: none)
normalize_freeze_observation: false     # keep the observation statistics fixed during training (the return statistics still update)
curriculum:
  levels: []                            # env config overrides of each training level, easiest first ([]: none)
  advance_at: 0.7                       # next level when the training success rate reaches this
  max_failures: 1.0                     # ... and at most this share of them ended in a collision, off-road or out of control
  window: 200                           # training episodes the success rate is taken over
  min_steps: 100000                     # [env steps] spent on a level at least
  demote_below: 0.0                     # back one level when the success rate falls below this (0: never)
  restart_after: 0                      # [env steps] on a level, then back to its start with a fresh stream (0: never)
  replay: 0.0                           # share of the envs kept on an earlier level (against forgetting; 0: none)
  replay_from: 0                        # first level those envs are drawn from
action_noise: null                      # std of Gaussian action noise (SAC/TD3), in action units
policy: MlpPolicy                       # SB3 policy class name
policy_kwargs:
  net_arch: [64, 64]                    # hidden layer sizes (of the critics too)
  activation: tanh                      # tanh or relu
  ortho_init: true                      # orthogonal initialisation (PPO only)
  log_std_init: null                    # initial log std of the Gaussian policy (PPO, SAC; null: SB3's)
  action_log_std: null                  # PPO: initial log std per action dimension, e.g. [-2.5, -1.0] (null: all alike)
  min_action_log_std: null              # PPO: floor of the log std per dimension, held at every rollout (null: none)
  bounded_mean: false                   # PPO on Box actions: tanh on the Gaussian's mean (stays inside [-1, 1]; agents/policies.py)
pretrain:
  demo_steps: 0                         # env steps of baseline driving recorded (0: no demonstrations)
  demo_noise: 0.1                       # std of the noise added to executed actions (DART)
  demo_seed: 500000                     # first episode seed of the demonstrations
  epochs: 30                            # passes of behaviour cloning over the demonstrations (0: no cloning)
  batch_size: 256                       # minibatch size of the cloning
  learning_rate: 0.001                  # Adam step size of the cloning
  value_warmup: 100000                  # [env steps] of RL with the actor frozen while the critic fits
  cache: true                           # reuse demonstrations recorded before with the same env and settings
  bc_weight: 0.0                        # λ of the behaviour-cloning term kept during RL (0: none)
  bc_decay_steps: 0                     # λ decays linearly to 0 over this many RL steps (0: constant)
  bc_batches: 8                         # cloning minibatches after each PPO update
algo_kwargs: {}                         # keyword arguments of the SB3 constructor (learning_rate, gamma, ...)
lr_schedule: constant                   # learning rate constant, or decaying linearly to 0 over the budget
device: cpu                             # torch device
progress_bar: true                      # tqdm bar with live return and overtake success
stats_window: 100                       # episodes in the live statistics
