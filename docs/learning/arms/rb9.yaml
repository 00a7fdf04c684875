# RB9: KH (ppo_rural_kh.yaml) with level 9 (one oncoming vehicle, no respawn delay) recycling traffic 100 m
# behind the ego instead of 250 m (traffic.range_behind; oncoming density 1.8 for the same one vehicle):
# the oncoming vehicle that has met the ego reappears 390-450 m ahead after ~2 s instead of ~6 s, so
# the empty oncoming lane is rare there and a pass has to be taken with the next vehicle in sight
extends: ppo_rural_kh
curriculum:
  levels:
    - {traffic.oncoming_density: 0.0, episode.start_in_passing_lane: 1.0, episode.initial_speed: [26.0, 30.0], episode.start_pass_progress: [0.6, 0.9], episode.duration: 20.0}
    - {traffic.oncoming_density: 0.0, episode.start_in_passing_lane: 1.0, episode.initial_speed: [26.0, 30.0], episode.start_pass_progress: [0.2, 0.9], episode.duration: 20.0}
    - {traffic.oncoming_density: 0.0, episode.start_in_passing_lane: 1.0, episode.initial_speed: [26.0, 30.0], episode.duration: 20.0}
    - {traffic.oncoming_density: 0.0, episode.start_in_passing_lane: 0.5, episode.duration: 20.0}
    - {traffic.oncoming_density: 0.0, episode.duration: 20.0}
    - {traffic.oncoming_density: 0.9, traffic.oncoming_respawn_delay: 60.0, episode.duration: 30.0}
    - {traffic.oncoming_density: 0.9, traffic.oncoming_respawn_delay: 30.0, episode.duration: 30.0}
    - {traffic.oncoming_density: 0.9, traffic.oncoming_respawn_delay: 15.0, episode.duration: 30.0}
    - {traffic.oncoming_density: 0.9, traffic.oncoming_respawn_delay: 5.0, episode.duration: 30.0}
    - {traffic.oncoming_density: 1.8, traffic.range_behind: 100.0, episode.duration: 30.0}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 60.0, episode.duration: 30.0, reward.K_headway: 0.5}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 30.0, episode.duration: 30.0, reward.K_headway: 0.5}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 15.0, episode.duration: 30.0, reward.K_headway: 0.5}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 5.0, episode.duration: 30.0, reward.K_headway: 0.5}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 2.0, episode.duration: 30.0, reward.K_headway: 0.5}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 1.0, episode.duration: 30.0, reward.K_headway: 0.5}
    - {reward.K_headway: 0.5}     # the full task
