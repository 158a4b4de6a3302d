# Hyperparameters of the RL baselines on BRHL/Track-v0, keyed by algorithm and variant.
# Plain values only: nothing here is evaluated. Keys are stable-baselines3 constructor arguments;
# `policy_kwargs.net_arch` is a list of layer sizes, `action_noise_std` (TD3 only) the std of Gaussian
# exploration noise on the normalized action.
# Variants: `torque` (the agent's action is the bionic torque), `residual` (the action is added,
# scaled by 0.3, to the PD baseline's), `memory` (the torque, with the previous trial in the
# observation), `residual_memory` (the residual, with that observation), `increment` (that
# observation; the PD action plus a feedforward the action changes from trial to trial) and
# `learned_gain` (the same feedforward, the action its learning gain); see baselines/brhl_baselines/rl.py.
#
# Training options, all off unless a key is present (read by brhl_baselines.train_rl, not passed to SB3):
# - `normalize`: true, or {norm_obs, norm_reward, clip_obs, clip_reward, epsilon}: train on VecNormalize
#   (observations, and rewards if norm_reward); the statistics are saved beside the model and exported.
# - `learning_rate` / `clip_range` as "lin_<value>": rl-zoo3's linear schedule, from <value> to 0.
# - `early_end_penalty`: a number (a lower bound of the per-step reward) or "observed" (the lowest reward
#   seen): at a blow-up, that reward times the steps left (brhl_baselines.rl.EarlyEndPenalty).
# - `policy_kwargs.log_std_init` (PPO): the initial log-std of the Gaussian policy (SB3's own key).
# - `domain_randomization`: a tuning condition's name (`combined`): train under its disturbances, a new
#   plant every 30 episodes, on seeds apart from the benchmark's.
# The entries under `presets` are used with `train_rl --preset NAME`, the same for every variant.
ppo:
  torque:
    learning_rate: 0.0003
    n_steps: 1600          # 10 trials per rollout
    batch_size: 160
    n_epochs: 10
    gamma: 0.98
    gae_lambda: 0.95
    clip_range: 0.2
    ent_coef: 0.0
    policy_kwargs: {net_arch: [64, 64]}
  residual:
    learning_rate: 0.0003
    n_steps: 1600
    batch_size: 160
    n_epochs: 10
    gamma: 0.98
    gae_lambda: 0.95
    clip_range: 0.2
    ent_coef: 0.0
    policy_kwargs: {net_arch: [64, 64]}
  memory:
    learning_rate: 0.0003
    n_steps: 4800          # one experiment of 30 trials per rollout
    batch_size: 480
    n_epochs: 10
    gamma: 0.98
    gae_lambda: 0.95
    clip_range: 0.2
    ent_coef: 0.0
    policy_kwargs: {net_arch: [64, 64]}
  residual_memory:
    learning_rate: 0.0003
    n_steps: 4800          # one experiment of 30 trials per rollout
    batch_size: 480
    n_epochs: 10
    gamma: 0.98
    gae_lambda: 0.95
    clip_range: 0.2
    ent_coef: 0.0
    policy_kwargs: {net_arch: [64, 64]}
  increment:
    learning_rate: 0.0003
    n_steps: 4800          # one experiment of 30 trials per rollout
    batch_size: 480
    n_epochs: 10
    gamma: 0.98
    gae_lambda: 0.95
    clip_range: 0.2
    ent_coef: 0.0
    # exploration noise accumulates from trial to trial through u_{k-1}: start it at std 0.37, not 1
    policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
  learned_gain:
    learning_rate: 0.0003
    n_steps: 4800          # one experiment of 30 trials per rollout
    batch_size: 480
    n_epochs: 10
    gamma: 0.98
    gae_lambda: 0.95
    clip_range: 0.2
    ent_coef: 0.0
    # exploration noise accumulates from trial to trial through u_{k-1}: start it at std 0.37, not 1
    policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
sac:
  torque:
    learning_rate: 0.0003
    buffer_size: 100000
    learning_starts: 800
    batch_size: 256
    tau: 0.005
    gamma: 0.98
    train_freq: 1
    gradient_steps: 1
    policy_kwargs: {net_arch: [64, 64]}
  residual:
    learning_rate: 0.0003
    buffer_size: 100000
    learning_starts: 800
    batch_size: 256
    tau: 0.005
    gamma: 0.98
    train_freq: 1
    gradient_steps: 1
    policy_kwargs: {net_arch: [64, 64]}
  memory:
    learning_rate: 0.0003
    buffer_size: 100000
    learning_starts: 800
    batch_size: 256
    tau: 0.005
    gamma: 0.98
    train_freq: 1
    gradient_steps: 1
    policy_kwargs: {net_arch: [64, 64]}
  residual_memory:
    learning_rate: 0.0003
    buffer_size: 100000
    learning_starts: 800
    batch_size: 256
    tau: 0.005
    gamma: 0.98
    train_freq: 1
    gradient_steps: 1
    policy_kwargs: {net_arch: [64, 64]}
  increment:
    learning_rate: 0.0003
    buffer_size: 100000
    learning_starts: 800
    batch_size: 256
    tau: 0.005
    gamma: 0.98
    train_freq: 1
    gradient_steps: 1
    policy_kwargs: {net_arch: [64, 64]}
  learned_gain:
    learning_rate: 0.0003
    buffer_size: 100000
    learning_starts: 800
    batch_size: 256
    tau: 0.005
    gamma: 0.98
    train_freq: 1
    gradient_steps: 1
    policy_kwargs: {net_arch: [64, 64]}
td3:
  torque:
    learning_rate: 0.001
    buffer_size: 100000
    learning_starts: 800
    batch_size: 256
    tau: 0.005
    gamma: 0.98
    train_freq: 1
    gradient_steps: 1
    action_noise_std: 0.1
    policy_kwargs: {net_arch: [64, 64]}
  residual:
    learning_rate: 0.001
    buffer_size: 100000
    learning_starts: 800
    batch_size: 256
    tau: 0.005
    gamma: 0.98
    train_freq: 1
    gradient_steps: 1
    action_noise_std: 0.1
    policy_kwargs: {net_arch: [64, 64]}
  memory:
    learning_rate: 0.001
    buffer_size: 100000
    learning_starts: 800
    batch_size: 256
    tau: 0.005
    gamma: 0.98
    train_freq: 1
    gradient_steps: 1
    action_noise_std: 0.1
    policy_kwargs: {net_arch: [64, 64]}
  residual_memory:
    learning_rate: 0.001
    buffer_size: 100000
    learning_starts: 800
    batch_size: 256
    tau: 0.005
    gamma: 0.98
    train_freq: 1
    gradient_steps: 1
    action_noise_std: 0.1
    policy_kwargs: {net_arch: [64, 64]}
  increment:
    learning_rate: 0.001
    buffer_size: 100000
    learning_starts: 800
    batch_size: 256
    tau: 0.005
    gamma: 0.98
    train_freq: 1
    gradient_steps: 1
    action_noise_std: 0.1
    policy_kwargs: {net_arch: [64, 64]}
  learned_gain:
    learning_rate: 0.001
    buffer_size: 100000
    learning_starts: 800
    batch_size: 256
    tau: 0.005
    gamma: 0.98
    train_freq: 1
    gradient_steps: 1
    action_noise_std: 0.1
    policy_kwargs: {net_arch: [64, 64]}
presets:
  # Torque PPO as the field trains a policy that is scored under disturbance: the torque variant's
  # settings with domain randomization over the combined scenario's disturbances, VecNormalize, an initial
  # log-std below 0, a linear learning-rate decay and a blow-up that never pays. Fixed before any run.
  dr:
    ppo:
      learning_rate: lin_3e-4
      n_steps: 1600          # 10 trials per rollout
      batch_size: 160
      n_epochs: 10
      gamma: 0.98
      gae_lambda: 0.95
      clip_range: 0.2
      ent_coef: 0.0
      normalize: true
      early_end_penalty: observed
      domain_randomization: combined
      policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
  # The dr preset with the best configuration of the Optuna search of dr's hyperparameters (trial 14 of
  # benchmarks/results/search_rl.json: 24 configurations x 150k steps on training seed 10, scored on seeds
  # 50-54 of the four tuning conditions; 0.705 deg against the dr preset's 7.29 deg there).
  dr_search:
    ppo:
      learning_rate: lin_0.000721077
      n_steps: 1600
      batch_size: 80
      n_epochs: 10
      gamma: 0.98
      gae_lambda: 0.95
      clip_range: 0.2
      ent_coef: 0.001
      normalize: true
      early_end_penalty: observed
      domain_randomization: combined
      policy_kwargs: {net_arch: [64, 64], log_std_init: -0.6944099795617199}
  # rl-zoo3's settings for the PyBullet locomotion tasks (hyperparams/sac.yml and td3.yml of rl-zoo3 2.9:
  # HalfCheetahBulletEnv-v0's defaults, with Walker2DBulletEnv-v0's linear learning rate for SAC); rl-zoo3
  # trains them for 1 M steps. Not what the shipped models used.
  zoo:
    sac:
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
      policy_kwargs: {log_std_init: -3, net_arch: [400, 300], use_expln: true}
    td3:
      learning_rate: 0.0007
      buffer_size: 200000
      learning_starts: 10000
      batch_size: 256
      gamma: 0.98
      train_freq: 1
      gradient_steps: 1
      action_noise_std: 0.1
      policy_kwargs: {net_arch: [400, 300]}
