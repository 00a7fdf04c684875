# KH (ppo_rural_kh.yaml) with a 40 s horizon at 5 Hz (gamma 0.995 per 0.2 s), the shaping's gamma with it
extends: ppo_rural_kh
env_config:
  reward:
    progress_gamma: 0.995
algo_kwargs:
  gamma: 0.995
