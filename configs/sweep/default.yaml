# The sensitivity study of overtaking-task.md: PPO agents trained over K_overtake x K_goback x seeds, every
# cell evaluated on the same 100 held-out episodes (seeds 2000000..2000099).
# 3 x 3 x 2 = 18 cells: ~30 min on this 2-core machine (two cells at a time).
# `python -m agents.sweep --config default [--resume] [--address ADDR]`; keys: `python -m agents.sweep --help`.
#
# Every cell trains ppo_rural: the policy is cloned from the rule-based baseline (the demonstrations do not
# depend on the reward, so they are recorded once and cached) and PPO then trains it for 500k steps on the
# cell's reward. The cells differ only in K_overtake and K_goback (and the seed); what the study shows is
# how far each weight moves an agent that can already overtake. An earlier sweep from scratch (no cloning)
# is in docs/sweep/scratch/: no agent ever passed, so the weights could not act.
# The train config and the env scenario are snapshotted when the sweep starts (train_config.yaml).
train_config: ppo_rural
grid:
  env_config.reward.K_overtake: [0.5, 2.0, 5.0]
  env_config.reward.K_goback: [0.0, 1.0, 3.0]
seeds: [0, 1]
train_overrides:
  total_timesteps: 500000                # [env steps] of RL per cell, after the cloning
  eval_freq: 0                           # no periodic evaluation inside training: the sweep evaluates
  checkpoint_freq: 0
  progress_bar: false
eval_episodes: 100
eval_seed: 2000000
eval_model: final
max_failures: 1
cpus_per_trial: 1
metrics: [success, went_back, collision, time_in_oncoming, collision_head_on, passes_per_km, mean_speed, return]
