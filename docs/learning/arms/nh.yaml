# NH (configs/train/ppo_rural.yaml since the fifteenth session): NET ([256, 256] networks on KH) with the
# cost of following closer than 1 s doubled (reward.K_headway 1.0 where KH has 0.5: levels 10-15 and the full task)
extends: net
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
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 60.0, episode.duration: 30.0, reward.K_headway: 1.0}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 30.0, episode.duration: 30.0, reward.K_headway: 1.0}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 15.0, episode.duration: 30.0, reward.K_headway: 1.0}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 5.0, episode.duration: 30.0, reward.K_headway: 1.0}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 2.0, episode.duration: 30.0, reward.K_headway: 1.0}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 1.0, episode.duration: 30.0, reward.K_headway: 1.0}
    - {reward.K_headway: 1.0}
