# rl-zoo3 hyperparameters of SAC (torque variant, preset zoo) on BRHL/Track-v0, written by
# `python -m brhl_baselines.zoo` from rl_hyperparameters.yaml. Train with:
#   python -m rl_zoo3.train --algo sac --env BRHL/Track-v0 --gym-packages brhl_gym -conf <this file>
BRHL/Track-v0:
  n_timesteps: 1000000
  policy: MlpPolicy
  learning_rate: lin_7.3e-4
  buffer_size: 300000
  learning_starts: 10000
  batch_size: 256
  ent_coef: auto
  gamma: 0.98
  tau: 0.02
  train_freq: 8
  gradient_steps: 8
  use_sde: true
  policy_kwargs: dict(log_std_init=-3, net_arch=[400, 300], use_expln=True)
