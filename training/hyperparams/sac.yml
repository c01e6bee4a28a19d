# SAC hyperparameters per environment (the rl-baselines3-zoo layout). Residual practice: the actor's
# mean layer starts at zero (training starts exactly at the analytic baseline), observations are
# normalised (VecNormalize, statistics saved beside the policy), actions are in [-1, 1] and scaled by
# the env's residual_limit_nm.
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
  tau: 0.01
  # One gradient step per 4 transitions (2 envs, every 2nd vector step): gradient steps were 2/3 of the
  # wall time at one per 2 transitions, and the learning curves did not suffer (docs/fast-device.md)
  train_freq: 2
  gradient_steps: 1
  ent_coef: auto_0.01  # start small: with rewards of order -1 per step an initial 1.0 drowns them (measured)
  target_entropy: -6.0
  use_sde: false
  policy_kwargs:
    net_arch: [128, 128]  # 64 x 64 with batch 128 was 3.4x cheaper per gradient step but learned far less (docs/fast-device.md)
    log_std_init: -2.0
  env_kwargs: {}
DeltaHapticWall-v0: *free
DeltaHapticHold-v0: *free
DeltaHapticRandomized-v0: *free
