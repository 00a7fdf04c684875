# The default continuous agent: PPO on [steer, pedal] from the reward alone (no demonstrations), at the
# target budget of 2e6 env steps. It is KH (ppo_rural_kh.yaml, this file from the twelfth to the fourteenth
# session: the 5 Hz reverse and thinned-traffic curriculum of ppo_rural_reverse_5hz.yaml with a pass worth 5
# and the headway cost on the levels with two oncoming vehicles) with two changes, measured on eight
# training seeds (docs/learning.md, "Larger networks with a doubled headway cost", fifteenth session):
# - [256, 256] policy and value networks ([128, 128]): the curriculum is passed sooner and success rises
#   (NET, this change alone: seven seeds of eight on the full task by 1.64e6 steps, 66.9 % / 10.8 %);
# - the cost of following closer than 1 s doubled (reward.K_headway 1.0, 0.5 in KH) wherever KH has it
#   (levels 10-15 and the full task), against NET's tailgating rear-ends.
# Held out on the full task (200 episodes, seeds 3 000 000..), eight seeds: 66.6 % success [34, 94.5] /
# 5.6 % collisions [2, 10], pooled 66.6 % [64.3, 68.9] / 5.6 % [4.5, 6.8], 1.39 passes/km; KH on the same
# seeds 52.7 % / 6.2 %, 0.92. Seed by seed +13.9 points of success (better on 6 of 8; a bootstrap over
# seeds gives [-7.8, +34.5]) and -0.6 points of collisions ([-2.8, +1.6]). The target (>= 90 % / <= 1 %
# within 2e6 steps) is NOT met: decisions (ppo_rural_meta.yaml) meet it from the reward alone.
# The five-level config this file held before the eleventh session (it does not learn to pass) is
# ppo_rural_flat.yaml. Keys: `python train.py --help`.
extends: ppo_rural_kh             # every key as there, except these
policy_kwargs:
  net_arch: [256, 256]            # ([128, 128] in KH) policy and value networks
curriculum:
  levels:                         # KH's, with reward.K_headway 1.0 where KH has 0.5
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
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 60.0, episode.duration: 30.0, reward.K_headway: 1.0}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 30.0, episode.duration: 30.0, reward.K_headway: 1.0}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 15.0, episode.duration: 30.0, reward.K_headway: 1.0}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 5.0, episode.duration: 30.0, reward.K_headway: 1.0}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 2.0, episode.duration: 30.0, reward.K_headway: 1.0}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 1.0, episode.duration: 30.0, reward.K_headway: 1.0}
    - {reward.K_headway: 1.0}     # the full task
