# NH: NET ([256, 256] networks on KH) with the cost of following closer than 1 s doubled (reward.K_headway 1.0
# where KH has 0.5: levels 10-15 and the full task). It is configs/train/ppo_rural.yaml since the fifteenth
# session; tests/test_train.py checks it against NET and KH, so a change of ppo_rural.yaml shows there (then
# write NH out here, as KH was kept in ppo_rural_kh.yaml).
extends: ppo_rural
