# NET: ppo_rural (KH) with [256, 256] policy and value networks ([128, 128])
extends: ppo_rural
policy_kwargs:
  net_arch: [256, 256]
