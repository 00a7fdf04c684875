# ppo_rural (KH) with the learning rate held up until the last level (lr_schedule last_level_linear)
extends: ppo_rural
lr_schedule: last_level_linear
