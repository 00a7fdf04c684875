# SR: KH (ppo_rural_kh.yaml) with a quarter of the episodes of levels 10-15 starting 90-95 % through a pass
# (in the oncoming lane, beside the passed vehicle): the return, then the next vehicle, inside 30 s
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
    - {traffic.oncoming_density: 0.9, episode.duration: 30.0}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 60.0, episode.duration: 30.0, reward.K_headway: 0.5, episode.start_in_passing_lane: 0.25, episode.start_pass_progress: [0.9, 0.95]}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 30.0, episode.duration: 30.0, reward.K_headway: 0.5, episode.start_in_passing_lane: 0.25, episode.start_pass_progress: [0.9, 0.95]}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 15.0, episode.duration: 30.0, reward.K_headway: 0.5, episode.start_in_passing_lane: 0.25, episode.start_pass_progress: [0.9, 0.95]}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 5.0, episode.duration: 30.0, reward.K_headway: 0.5, episode.start_in_passing_lane: 0.25, episode.start_pass_progress: [0.9, 0.95]}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 2.0, episode.duration: 30.0, reward.K_headway: 0.5, episode.start_in_passing_lane: 0.25, episode.start_pass_progress: [0.9, 0.95]}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 1.0, episode.duration: 30.0, reward.K_headway: 0.5, episode.start_in_passing_lane: 0.25, episode.start_pass_progress: [0.9, 0.95]}
    - {reward.K_headway: 0.5}     # the full task
