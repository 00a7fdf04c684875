# The sensitivity study of overtaking-task.md on agents that learn from the reward alone: PPO on the
# manoeuvre decisions (configs/train/ppo_rural_meta.yaml, no demonstrations) trained over
# K_overtake x K_goback x 5 seeds, every agent evaluated on the same 200 held-out episodes
# (seeds 2000000..2000199). 4 x 3 x 5 = 60 agents of 5e5 env steps each: ~3 h on this 2-core machine
# (two at a time). `python -m agents.sweep --config default [--resume] [--address ADDR]`;
# keys: `python -m agents.sweep --help`. The earlier sweeps are in docs/sweep/cloned/ (fine-tuned clones of
# the rule-based baseline) and docs/sweep/scratch/ (from scratch before the two-event reward: no agent passed).
# The train config and the env scenario are snapshotted when the sweep starts (train_config.yaml).
train_config: ppo_rural_meta
grid:
  env_config.reward.K_overtake: [0.5, 1.0, 2.0, 5.0]
  env_config.reward.K_goback: [0.0, 1.0, 3.0]
seeds: [0, 1, 2, 3, 4]
train_overrides:
  total_timesteps: 500000                # [env steps] per agent: the learning curves flatten by then
  eval_freq: 0                           # no validation inside training: the sweep evaluates
  checkpoint_freq: 0
  progress_bar: false
eval_episodes: 200
eval_seed: 2000000
eval_model: final
max_failures: 1
cpus_per_trial: 1
metrics: [success, collision, collision_head_on, time_in_oncoming, went_back, pass_time, passes_per_km, mean_speed]
