# KH (ppo_rural_kh.yaml) with start speeds 12-24 m/s (18-24 elsewhere) on levels 10-15: pull-outs without the start's closing speed, as after a while of following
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
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 60.0, episode.duration: 30.0, reward.K_headway: 0.5, episode.initial_speed: [12.0, 24.0]}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 30.0, episode.duration: 30.0, reward.K_headway: 0.5, episode.initial_speed: [12.0, 24.0]}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 15.0, episode.duration: 30.0, reward.K_headway: 0.5, episode.initial_speed: [12.0, 24.0]}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 5.0, episode.duration: 30.0, reward.K_headway: 0.5, episode.initial_speed: [12.0, 24.0]}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 2.0, episode.duration: 30.0, reward.K_headway: 0.5, episode.initial_speed: [12.0, 24.0]}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 1.0, episode.duration: 30.0, reward.K_headway: 0.5, episode.initial_speed: [12.0, 24.0]}
    - {reward.K_headway: 0.5}
