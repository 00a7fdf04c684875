# KO10: ppo_rural (KH) with a pass worth 10 (5) on every level
extends: ppo_rural
env_config:
  reward:
    K_overtake: 10.0
