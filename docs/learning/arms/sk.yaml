# KH (ppo_rural_kh.yaml) without levels 12-15 (two oncoming vehicles, tau 15, 5, 2, 1 s): from tau 30 s straight to the full task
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
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 60.0, episode.duration: 30.0, reward.K_headway: 0.5}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 30.0, episode.duration: 30.0, reward.K_headway: 0.5}
    - {reward.K_headway: 0.5}
