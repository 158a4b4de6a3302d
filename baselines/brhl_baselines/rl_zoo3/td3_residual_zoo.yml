# rl-zoo3 hyperparameters of TD3 (residual variant, preset zoo) on BRHL/Track-v0, written by
# `python -m brhl_baselines.zoo` from rl_hyperparameters.yaml. Train with:
#   python -m rl_zoo3.train --algo td3 --env BRHL/Track-v0 --gym-packages brhl_gym -conf <this file>
BRHL/Track-v0:
  n_timesteps: 1000000
  policy: MlpPolicy
  noise_type: normal
  noise_std: 0.1
  learning_rate: 0.0007
  buffer_size: 200000
  learning_starts: 10000
  batch_size: 256
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: dict(net_arch=[400, 300])
  env_wrapper: brhl_baselines.rl.ResidualActionWrapper
