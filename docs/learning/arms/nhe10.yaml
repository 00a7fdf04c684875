# NHE10: NH (ppo_rural.yaml since the fifteenth session) with 10 epochs per update (5): twice the gradient steps
extends: nh
algo_kwargs:
  n_epochs: 10
