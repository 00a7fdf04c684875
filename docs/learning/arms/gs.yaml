# GS: KH (ppo_rural_kh.yaml) with the lane features' gap scale g0 120 m (30 in the env): the oncoming lane's front gap
# at 150-400 m reads 0.56-0.77 instead of 0.83-0.93 (nothing visible: 1)
extends: ppo_rural_kh
env_config:
  observation:
    gap_scale: 120.0
