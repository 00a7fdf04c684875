# Every key of a sweep config with its value, but the three that make a sweep (`train_config`, `grid`,
# `seeds`): each file of configs/sweep/ extends this one (implicitly, `extends: base`) and must name
# those itself. Keys: `python -m agents.sweep --help`.
train_overrides: {}                     # dotted train-config key -> value, applied to every cell
eval_episodes: 200                      # held-out evaluation episodes per cell
eval_seed: 2000000                      # first evaluation seed (held out from training 0.. and validation 1000000..)
eval_model: final                       # evaluate model.zip (final) or best_model.zip (best on validation)
max_failures: 1                         # retries of a failed trial before it is reported as error
cpus_per_trial: 1.0                     # Ray CPUs reserved per cell
metrics: [success, went_back, collision, time_in_oncoming, offroad, passes_per_km, mean_speed, return]
