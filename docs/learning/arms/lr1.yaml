# LR1: ppo_rural (KH) with learning rate 1e-4 (3e-4), decaying linearly to 0 as there
extends: ppo_rural
algo_kwargs:
  learning_rate: 1.0e-4
