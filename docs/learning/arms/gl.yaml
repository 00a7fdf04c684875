# GL: KH (ppo_rural_kh.yaml) with GAE lambda 0.98 (0.95): the outcome of a pull-out, 3-5 s (15-25 decisions) later,
# reaches the decision with weight (0.99 x 0.98)^20 = 0.55 instead of 0.26
extends: ppo_rural_kh
algo_kwargs:
  gae_lambda: 0.98
