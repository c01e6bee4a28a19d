# TD3 hyperparameters per environment (Johannink et al. 2019 trained residuals with TD3).
DeltaHaptic-v0: &free
  n_timesteps: 180000
  n_envs: 2
  vec_env: subproc
  normalize_obs: true
  policy: MlpPolicy
  learning_rate: 0.0003
  buffer_size: 300000
  batch_size: 256
  learning_starts: 500  # SB3 acts uniformly at random before this: keep the warm-up short for a residual
  gamma: 0.9
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  action_noise_std: 0.05
  policy_kwargs:
    net_arch: [128, 128]
  env_kwargs: {}
DeltaHapticWall-v0: *free
DeltaHapticHold-v0: *free
DeltaHapticRandomized-v0: *free
