# ppo_rural_reverse.yaml at a 5 Hz decision rate and the target budget (2e6 env steps): the same
# curriculum, reward and network, with every setting that is a time in steps rescaled to keep its
# meaning in seconds: gamma 0.99 (= 0.995 per 0.1 s, a 20 s horizon), curriculum.min_steps 25 000 and
# restart_after 5e5 (half), and the action noise std / sqrt(2) (a noise sample is held twice as long).
# configs/train/ppo_rural.yaml (the default continuous agent) extends it with a pass worth 5 and the headway cost on levels 10-15.
# The rule-based driver on these actions at 5 Hz: 95 % success, 0 % collisions (200 held-out episodes;
# at 10 Hz 95.5 %, at 2 Hz 94 %). The first oncoming vehicle (level 5) is passed within 8-17e4 steps
# instead of 3.2-7.7e5 at 10 Hz. One change of its own: the cost of following closer than 1 s
# (reward.K_headway 0.5) is on the last two levels before the full task as well (tau 2 s and 1 s): the
# collisions of the seeds that pass were mostly nosing into the truck ahead after 30 s of following,
# a time the 30 s levels never reach. Eight seeds at 2e6, held out on the full task (200 episodes,
# seeds 3 000 000..): 38.4 % success [0, 57] / 6.3 % collisions [1.5, 33.5] (seven seeds 1.5-3.5 %);
# with the cost on the full task only 40.7 % / 15.4 % [2, 54.5]. Seed 3 stalls at its first pull-out
# from its own lane (level 4). docs/learning.md, "The target budget ... the decision rate (ninth
# session)" and "Starts part-way through the pull-out, and the collisions after 30 s (eleventh
# session)". The target (>= 90 % / <= 1 % in <= 2e6 steps, 5 seeds) is not met. Keys: `python train.py --help`.
extends: ppo_rural_reverse      # every key as there, except these
env_config:
  simulation:
    policy_frequency: 5           # [Hz] an action every 0.2 s (10 in ppo_rural_reverse.yaml)
  reward:
    progress_gamma: 0.99          # = algo_kwargs.gamma
total_timesteps: 2000000        # [env steps], summed over the environments (the target budget)
curriculum:
  levels:                       # ppo_rural_reverse.yaml's, with reward.K_headway on the last two before the full task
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
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 60.0, episode.duration: 30.0}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 30.0, episode.duration: 30.0}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 15.0, episode.duration: 30.0}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 5.0, episode.duration: 30.0}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 2.0, episode.duration: 30.0, reward.K_headway: 0.5}
    - {traffic.oncoming_density: 3.0, traffic.oncoming_respawn_delay: 1.0, episode.duration: 30.0, reward.K_headway: 0.5}
    - {reward.K_headway: 0.5}     # the full task
  min_steps: 25000              # (50 000 at 10 Hz)
  restart_after: 500000         # (1e6 at 10 Hz) a level not passed in 5e5 steps: back to its start, fresh stream
policy_kwargs:
  action_log_std: [-1.85, -1.35]  # ppo_rural_reverse's std / sqrt(2): steering 0.16 (x 0.06 rad), pedal 0.26
algo_kwargs:
  gamma: 0.99                   # ~20 s horizon at 5 Hz (0.995 at 10 Hz)
