# NET: KH (ppo_rural_kh.yaml) with [256, 256] policy and value networks ([128, 128])
extends: ppo_rural_kh
policy_kwargs:
  net_arch: [256, 256]
