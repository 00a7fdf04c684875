# LR1: KH (ppo_rural_kh.yaml) with learning rate 1e-4 (3e-4), decaying linearly to 0 as there
extends: ppo_rural_kh
algo_kwargs:
  learning_rate: 1.0e-4
