# NSR: SR (a quarter of the episodes of levels 10-15 start 90-95 % through a pass) with NET's
# [256, 256] policy and value networks ([128, 128])
extends: sr
policy_kwargs:
  net_arch: [256, 256]
