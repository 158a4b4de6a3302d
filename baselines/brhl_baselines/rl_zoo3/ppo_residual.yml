# rl-zoo3 hyperparameters of PPO (residual variant) on BRHL/Track-v0, written by
# `python -m brhl_baselines.zoo` from rl_hyperparameters.yaml. Train with:
#   python -m rl_zoo3.train --algo ppo --env BRHL/Track-v0 --gym-packages brhl_gym -conf <this file>
BRHL/Track-v0:
  n_timesteps: 1000000
  policy: MlpPolicy
  learning_rate: 0.0003
  n_steps: 1600
  batch_size: 160
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: dict(net_arch=[64, 64])
  env_wrapper: brhl_baselines.rl.ResidualActionWrapper
