# ppo_rural_reverse.yaml at a 5 Hz decision rate and the target budget (2e6 env steps): the same
# curriculum, reward and network, with every setting that is a time in steps rescaled to keep its
# meaning in seconds: gamma 0.99 (= 0.995 per 0.1 s, a 20 s horizon), curriculum.min_steps 25 000 and
# restart_after 5e5 (half), and the action noise std / sqrt(2) (a noise sample is held twice as long).
# The rule-based driver on these actions at 5 Hz: 95 % success, 0 % collisions (200 held-out episodes;
# at 10 Hz 95.5 %, at 2 Hz 94 %). The first oncoming vehicle (level 5) is passed within 8-17e4 steps
# instead of 3.2-7.7e5 at 10 Hz, and three seeds of five reach the full task before 2e6 steps (at
# 10 Hz none). Five seeds at 2e6, held out on the full task (200 episodes, seeds 3 000 000..):
# 37.8 % success [0, 58.5] / 18.8 % collisions [2, 54.5]; seeds 0, 1: 58.5 % / 2 %, 50.5 % / 2 %;
# seed 3 stalls at its first pull-out from its own lane (level 4). Twice the budget (seeds 0, 1): 44-45 %.
# docs/learning.md, "The target budget: ... the decision rate (ninth session)". The target (>= 90 % /
# <= 1 % in <= 2e6 steps, 5 seeds) is not met. Keys: `python train.py --help`.
extends: ppo_rural_reverse      # every key as there, except these
env_config:
  simulation:
    policy_frequency: 5           # [Hz] an action every 0.2 s (10 in ppo_rural_reverse.yaml)
  reward:
    progress_gamma: 0.99          # = algo_kwargs.gamma
total_timesteps: 2000000        # [env steps], summed over the environments (the target budget)
curriculum:
  min_steps: 25000              # (50 000 at 10 Hz)
  restart_after: 500000         # (1e6 at 10 Hz) a level not passed in 5e5 steps: back to its start, fresh stream
policy_kwargs:
  action_log_std: [-1.85, -1.35]  # ppo_rural_reverse's std / sqrt(2): steering 0.16 (x 0.06 rad), pedal 0.26
algo_kwargs:
  gamma: 0.99                   # ~20 s horizon at 5 Hz (0.995 at 10 Hz)
