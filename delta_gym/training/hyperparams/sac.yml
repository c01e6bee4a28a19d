# SAC hyperparameters in the rl-baselines3-zoo format, one entry per env id: `delta-gym train` reads
# this file, and so does the zoo:
#   python -m rl_zoo3.train --algo sac --env delta_gym:DeltaHaptic-v0 --gym-packages delta_gym -conf <this file>
# The zoo looks an entry up by the id as given to --env, so every id is listed with and without the
# `delta_gym:` prefix. Residual practice (each found by a failed run):
# - ResidualZeroInit zeroes the actor's mean layer (training starts exactly at the analytic baseline)
#   and sets SAC's log-std head to log_std_init (std e^-2: a random initial std of ~1 saturated the
#   residual and made early episodes 5-10x worse than the baseline);
# - observations are normalised (VecNormalize; rewards are not), actions are in [-1, 1] and scaled by
#   the env's residual_limit_nm;
# - the entropy coefficient starts at 0.01 (with rewards of order -1 per step an initial 1.0 drowns them);
# - SB3's uniformly random warm-up is kept to 500 steps.
# HapticMetrics logs the felt-force RMS, wall error, failures and drift of evaluation episodes to
# SB3's logger (TensorBoard; W&B with the zoo's --track).
DeltaHaptic-v0: &sac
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
  policy_kwargs: {net_arch: [128, 128], log_std_init: -2.0}
  env_kwargs: {}
  env_wrapper: null  # e.g. a gymnasium wrapper's dotted name, or [{name: kwargs}, ...]
  # frame_stack: 2   # the zoo's observation stacking; not set: the benchmark feeds single observations
  callback:
    - delta_gym.training.callbacks.ResidualZeroInit: {log_std_init: -2.0, verbose: 1}
    - delta_gym.training.callbacks.HapticMetrics: {eval_freq: 20000}
DeltaHapticWall-v0: *sac
DeltaHapticHold-v0: *sac
DeltaHapticRandomized-v0: *sac
DeltaHapticMix-v0: *sac
delta_gym:DeltaHaptic-v0: *sac
delta_gym:DeltaHapticWall-v0: *sac
delta_gym:DeltaHapticHold-v0: *sac
delta_gym:DeltaHapticRandomized-v0: *sac
delta_gym:DeltaHapticMix-v0: *sac
