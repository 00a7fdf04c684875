# NS512: KH (ppo_rural_kh.yaml) with 512 steps per env per rollout (8192 per update, 256), batch 2048 (1024)
extends: ppo_rural_kh
algo_kwargs:
  n_steps: 512
  batch_size: 2048
