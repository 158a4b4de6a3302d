# rl-zoo3 hyperparameters of SAC (torque variant) on BRHL/Track-v0, written by
# `python -m brhl_baselines.zoo` from rl_hyperparameters.yaml. Train with:
#   python -m rl_zoo3.train --algo sac --env BRHL/Track-v0 --gym-packages brhl_gym -conf <this file>
BRHL/Track-v0:
  n_timesteps: 300000
  policy: MlpPolicy
  learning_rate: 0.0003
  buffer_size: 100000
  learning_starts: 800
  batch_size: 256
  tau: 0.005
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: dict(net_arch=[64, 64])
