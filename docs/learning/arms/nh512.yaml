# NH512: NH (ppo_rural.yaml since the fifteenth session) with [512, 512] policy and value networks ([256, 256])
extends: nh
policy_kwargs:
  net_arch: [512, 512]
