# KH (ppo_rural_kh.yaml) with the learning rate held up until the last level (lr_schedule last_level_linear)
extends: ppo_rural_kh
lr_schedule: last_level_linear
