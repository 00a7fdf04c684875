# A slice of the study with K_oncoming = 0: time in the oncoming lane costs nothing, so only K_goback pays
# for going back after a pass. K_goback {0, 1, 3} x 3 seeds at K_overtake 1, the agents of default.yaml
# otherwise (ppo_rural_meta, 5e5 env steps, the same 200 held-out episodes). ~30 min on 2 cores.
train_config: ppo_rural_meta
grid:
  env_config.reward.K_goback: [0.0, 1.0, 3.0]
seeds: [0, 1, 2]
train_overrides:
  total_timesteps: 500000
  eval_freq: 0
  checkpoint_freq: 0
  progress_bar: false
  env_config.reward.K_oncoming: 0.0
  env_config.reward.K_overtake: 1.0
eval_episodes: 200
eval_seed: 2000000
eval_model: final
max_failures: 1
cpus_per_trial: 1
metrics: [success, collision, time_in_oncoming, went_back, pass_time, passes_per_km, time_out_of_home]
