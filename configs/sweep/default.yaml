# The sensitivity study of overtaking-task.md: PPO agents trained over K_overtake x K_goback x seeds, every
# cell evaluated on the same 100 held-out episodes (seeds 2000000..2000099).
# 3 x 3 x 3 = 27 cells of 300k decisions: ~15-25 min on this 2-core machine (two cells at a time, ~1 min each).
# `python -m agents.sweep --config default [--resume] [--address ADDR]`; keys: `python -m agents.sweep --help`.
#
# Agent interface: the env's 5 discrete meta-actions (lane left/right, faster/slower, idle) decided at 1 Hz.
# With the continuous [steer, pedal] action at 10 Hz (ppo_rural as is) the agents of a 1M-step budget never
# complete a pass in training, so K_overtake and K_goback never enter the reward and every weight gives the
# bit-identical agent of its seed (checked: docs/sweep/README.md); at 10 Hz the meta-actions have the same
# problem (a random lane choice flips too fast to ever reach the oncoming lane). The train config and the
# env scenario are snapshotted when the sweep starts (train_config.yaml in the sweep folder).
train_config: ppo_rural
grid:
  env_config.reward.K_overtake: [0.5, 2.0, 5.0]
  env_config.reward.K_goback: [0.0, 1.0, 3.0]
seeds: [0, 1, 2]
train_overrides:
  env_config.action.type: discrete
  env_config.simulation.policy_frequency: 1   # [Hz] one decision per second (60 per episode)
  total_timesteps: 300000                # [decisions] per cell (= 83 h of driving, 5000 episodes)
  vec_env: batched                       # the natively batched env, 64 copies stepped as arrays
  n_envs: 64
  eval_freq: 0                           # no periodic evaluation inside training: the sweep evaluates
  checkpoint_freq: 0
  algo_kwargs.n_steps: 64                # 4096 decisions per PPO update
  algo_kwargs.batch_size: 512
  algo_kwargs.n_epochs: 5
eval_episodes: 100
eval_seed: 2000000
eval_model: final
max_failures: 1
cpus_per_trial: 1
metrics: [success, went_back, collision, time_in_oncoming, collision_head_on, passes_per_km, mean_speed, return]
