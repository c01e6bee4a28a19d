# TQC (sb3-contrib) hyperparameters in the rl-baselines3-zoo format: the SAC recipe (sac.yml, whose
# notes apply) plus TQC's distributional critics (25 quantiles per critic, 2 critics, the top 2
# quantiles of each dropped: the zoo's defaults for continuous control).
DeltaHaptic-v0: &tqc
  n_timesteps: 180000
  n_envs: 2
  normalize: {norm_obs: true, norm_reward: false, clip_obs: 10.0}
  policy: MlpPolicy
  learning_rate: 0.0003
  buffer_size: 300000
  batch_size: 256
  learning_starts: 500
  gamma: 0.9
  tau: 0.01
  # one gradient step per 4 transitions (2 envs, every 2nd vector step): gradient steps were 2/3 of the
  # wall time at one per 2 transitions, and the short-run learning curves did not suffer (README, "Training wall time")
  train_freq: 2
  gradient_steps: 1
  ent_coef: auto_0.01
  target_entropy: -6.0
  use_sde: false
  # 64 x 64 with batch 128 was 3.4x cheaper per gradient step but learned far less (README, training wall time)
  top_quantiles_to_drop_per_net: 2
  policy_kwargs: {net_arch: [128, 128], log_std_init: -2.0, n_quantiles: 25, n_critics: 2}
  env_kwargs: {}
  env_wrapper: null  # e.g. a gymnasium wrapper's dotted name, or [{name: kwargs}, ...]
  # frame_stack: 2   # the zoo's observation stacking; not set: the benchmark feeds single observations
  callback:
    - delta_gym.training.callbacks.ResidualZeroInit: {log_std_init: -2.0, verbose: 1}
    - delta_gym.training.callbacks.HapticMetrics: {eval_freq: 20000}
DeltaHapticWall-v0: *tqc
DeltaHapticHold-v0: *tqc
DeltaHapticRandomized-v0: *tqc
DeltaHapticMix-v0: *tqc
delta_gym:DeltaHaptic-v0: *tqc
delta_gym:DeltaHapticWall-v0: *tqc
delta_gym:DeltaHapticHold-v0: *tqc
delta_gym:DeltaHapticRandomized-v0: *tqc
delta_gym:DeltaHapticMix-v0: *tqc
