# KO10: KH (ppo_rural_kh.yaml) with a pass worth 10 (5) on every level
extends: ppo_rural_kh
env_config:
  reward:
    K_overtake: 10.0
