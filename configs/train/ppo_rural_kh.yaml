# KH: configs/train/ppo_rural.yaml from the twelfth to the fourteenth session (ppo_rural.yaml now extends it
# with [256, 256] networks and the headway cost doubled). PPO on [steer, pedal] from the reward alone, at the
# target budget of 2e6 env steps: ppo_rural_reverse_5hz.yaml (a reverse curriculum of start states
# part-way through the pass, then a thinned oncoming flow, at a 5 Hz decision rate) with two changes,
# both measured on eight training seeds (docs/learning.md, "What a pass is worth to the continuous
# agent", twelfth session):
# - a pass is worth 5 (reward.K_overtake; 1 in the env's reward and in ppo_rural_reverse_5hz.yaml), on
#   every level: the continuous sweep's best cell (docs/sweep/README.md, "The continuous agents"). The
#   curriculum's early levels pass about five times faster and no seed stalls at its first pull-out;
# - the cost of following closer than 1 s (reward.K_headway 0.5) on every level with two oncoming
#   vehicles (levels 10-15) and the full task, against the rear-ends that the larger pass reward brings.
# Held out on the full task (200 episodes, seeds 3 000 000..), eight seeds: 52.7 % success [18, 79] /
# 6.2 % collisions [3, 10.5], pooled 52.7 % [50.2, 55.1] / 6.2 % [5.1, 7.5], 0.92 passes/km; five of
# eight on the full task by 1.9e6 steps. ppo_rural_reverse_5hz.yaml (this file before 2026-12-18,
# twelfth session): 38.4 % / 6.3 %, pooled 38.4 % [36.1, 40.8] / 6.3 % [5.2, 7.6], 0.54 passes/km. More
# success at the same mean collisions, but on the seeds that pass the collisions are 3-10.5 % against
# 1.5-3.5 %. benchmarks/learning.py on seeds 0-4: 62.1 % / 7.2 % (README). The target (>= 90 % / <= 1 % within
# 2e6 steps) is NOT met: decisions (ppo_rural_meta.yaml) meet it from the reward alone.
# The arms of docs/learning.md (docs/learning/arms/) extend this file. Keys: `python train.py --help`.
extends: ppo_rural_reverse_5hz  # every key as there, except these
env_config:
  reward:
    K_overtake: 5.0               # (1 in the env and ppo_rural_reverse_5hz.yaml) a pass worth 5
curriculum:
  levels:                       # ppo_rural_reverse_5hz.yaml's, with reward.K_headway on levels 10-15 as well
    - {traffic.oncoming_density: 0.0, episode.start_in_passing_lane: 1.0, episode.initial_speed: [26.0, 30.0], episode.start_pass_progress: [0.6, 0.9], episode.duration: 20.0}
    - {traffic.oncoming_density: 0.0, episode.start_in_passing_lane: 1.0, episode.initial_speed: [26.0, 30.0], episode.start_pass_progress: [0.2, 0.9], episode.duration: 20.0}
    - {traffic.oncoming_density: 0.0, episode.start_in_passing_lane: 1.0, episode.initial_speed: [26.0, 30.0], episode.duration: 20.0}
    - {traffic.oncoming_density: 0.0, episode.start_in_passing_lane: 0.5, episode.duration: 20.0}
    - {traffic.oncoming_density: 0.0, episode.duration: 20.0}
    - {traffic.oncoming_density: 0.9, traffic.oncoming_respawn_delay: 60.0, episode.duration: 30.0}
    - {traffic.oncoming_density: 0.9, traffic.oncoming_respawn_delay: 30.0, episode.duration: 30.0}
    - {traffic.oncoming_density: 0.9, traffic.oncoming_respawn_delay: 15.0, episode.duration: 30.0}
    - {traffic.oncoming_density: 0.9, traffic.oncoming_respawn_delay: 5.0, episode.duration: 30.0}
    - {traffic.oncoming_density: 0.9, episode.duration: 30.0}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 60.0, episode.duration: 30.0, reward.K_headway: 0.5}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 30.0, episode.duration: 30.0, reward.K_headway: 0.5}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 15.0, episode.duration: 30.0, reward.K_headway: 0.5}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 5.0, episode.duration: 30.0, reward.K_headway: 0.5}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 2.0, episode.duration: 30.0, reward.K_headway: 0.5}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 1.0, episode.duration: 30.0, reward.K_headway: 0.5}
    - {reward.K_headway: 0.5}     # the full task
