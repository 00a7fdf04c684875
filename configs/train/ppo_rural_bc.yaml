# PPO on the rural road with continuous [steer, pedal], started from a clone of the rule-based baseline
# (pretrain:, agents/pretrain.py) and trained on the env's reward with a behaviour-cloning term kept
# during RL (pretrain.bc_weight, DAPG-style). 10^6 env steps in all: 2e5 of demonstrations + 8e5 of RL.
# On 5 seeds RL ends as safe as each run's own clone on the mean (clones 94.5 % success / 3.1 % collisions,
# final 94.7 % / 2.7 %, best_model.zip 95.7 % / 2.0 %; 200 held-out episodes, docs/learning.md), not on
# every seed; best_model.zip is selected on 200 validation episodes with the clone among the candidates. The default, ppo_rural_meta.yaml, learns
# from the reward alone. Keys: `python train.py --help`.
algo: ppo
env_id: overtake/Rural-v0
env_config:                     # overrides of configs/env/rural.yaml (the training reward; metrics ignore it)
  reward:
    K_speed: 0.3                  # (base 0.1) with 0.1 PPO learnt to crawl at 4 m/s: speed was worth too little
    K_collision: 300.0            # (base 10) 30-100 traded collisions (2-12 %) for passes after cloning
total_timesteps: 800000         # [env steps] of RL after the cloning, summed over the workers
n_envs: 16                      # environments stepped together
vec_env: batched                # batched | subproc (n_envs processes) | dummy; batched is ~5x faster here
seed: 0                         # training episodes use seeds 0, 1, 2, ...
eval_seed: 1000000              # held-out validation seeds 1000000 .. + eval_episodes - 1
eval_freq: 100000               # [env steps] between validations (best model kept)
eval_episodes: 200              # 40 validation episodes could not tell the clone (1 % collisions) from 2-4 %
checkpoint_freq: 100000         # [env steps]
normalize_reward: false
pretrain:                       # behaviour cloning of the rule-based baseline before RL
  demo_steps: 200000              # [env steps] of baseline driving (~75 s, cached for the next runs); 100k: 27 % collisions
  demo_noise: 0.1                 # executed action = baseline + N(0, 0.1²), label = baseline (DART)
  demo_seed: 500000               # demonstration episodes 500000.. (disjoint from training and evaluation seeds)
  epochs: 30
  batch_size: 256
  learning_rate: 1.0e-3
  value_warmup: 100000            # [env steps] the actor stays frozen while the critic learns its values
  cache: true
  bc_weight: 20.0                 # λ of the cloning term kept during RL (DAPG-style; 0: plain fine-tuning; 1 and 5: 4-4.5 % collisions)
  bc_decay_steps: 0               # [env steps] λ constant
  bc_batches: 32                  # cloning minibatches after each PPO update
policy_kwargs:
  net_arch: [64, 64]
  activation: tanh
  log_std_init: -2.0              # std 0.14, near the demonstrations' noise (with -1.0, K_collision 100: 0 % success)
algo_kwargs:
  learning_rate: 5.0e-5         # fine-tuning a cloned policy (3e-4 and 1e-4 drift away from it faster)
  n_steps: 256                  # per env: 4096 steps per update with 16 envs
  batch_size: 512
  n_epochs: 10
  gamma: 0.995                  # ~20 s horizon: a pass takes several seconds
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
