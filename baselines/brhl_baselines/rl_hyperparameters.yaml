# Hyperparameters of the RL baselines on BRHL/Track-v0, keyed by algorithm and variant.
# Plain values only: nothing here is evaluated. Keys are stable-baselines3 constructor arguments;
# `policy_kwargs.net_arch` is a list of layer sizes, `action_noise_std` (TD3 only) the std of Gaussian
# exploration noise on the normalized action.
# Variants: `torque` (the agent's action is the bionic torque), `residual` (the action is added,
# scaled by 0.3, to the PD baseline's), `memory` (the torque, with the previous trial in the
# observation), `residual_memory` (the residual, with that observation), `increment` (that
# observation; the PD action plus a feedforward the action changes from trial to trial) and
# `learned_gain` (the same feedforward, the action its learning gain); see baselines/brhl_baselines/rl.py.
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
