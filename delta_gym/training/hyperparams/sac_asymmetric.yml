# Privileged learning: SAC with an asymmetric critic (docs/training.md, "Privileged learning: an
# asymmetric critic"). `delta-gym train --algo sac --recipe asymmetric` reads this file.
# The env is wrapped in delta_gym.envs.privileged.PrivilegedObservation: a Dict observation with
# "device" (the env's own observation: no force sensor, the virtual force sensor's estimate) and
# "privileged" (the true hand force, true velocities and acceleration, the operator's target, the
# world's force, the arm). AsymmetricSACPolicy's actor reads only "device", its critics both;
# VecNormalize normalises both keys. The loader runs the actor on the flat device observation.
# `policy` is a dotted class name, which `delta-gym train` imports (rl-zoo3 does not: use
# `delta-gym train` for this recipe).
# The residual practice of sac.yml is kept: ResidualZeroInit, log-std -2, ent_coef auto_0.01,
# 500 warm-up steps, gamma 0.9, batch 256, net [128, 128], one gradient step per 4 transitions.
DeltaHaptic-v0: &asym
  n_timesteps: 180000
  n_envs: 2
  normalize: {norm_obs: true, norm_reward: false, clip_obs: 10.0}
  policy: delta_gym.training.asymmetric.AsymmetricSACPolicy
  learning_rate: 0.0003
  buffer_size: 300000
  batch_size: 256
  learning_starts: 500
  gamma: 0.9
  tau: 0.01
  train_freq: 2
  gradient_steps: 1
  ent_coef: auto_0.01
  target_entropy: -6.0
  use_sde: false
  policy_kwargs: {net_arch: [128, 128], log_std_init: -2.0}
  env_kwargs: {observer: true}
  env_wrapper: delta_gym.envs.privileged.PrivilegedObservation
  callback:
    - delta_gym.training.callbacks.ResidualZeroInit: {log_std_init: -2.0, verbose: 1}
    - delta_gym.training.callbacks.HapticMetrics: {eval_freq: 20000}
# The Mix world (randomised operators and devices, walls, holds, let-go) behind the device's gates:
# the contact gate (kept out of the observation), the hand gate (judged by the virtual force sensor)
# and the soft boundary.
DeltaHapticMix-v0: &asym_mix
  <<: *asym
  n_timesteps: 150000
  env_kwargs: {observer: true, hand_gate: true, contact_gate: {observe: false}, soft_boundary: true}
delta_gym:DeltaHaptic-v0: *asym
delta_gym:DeltaHapticMix-v0: *asym_mix
