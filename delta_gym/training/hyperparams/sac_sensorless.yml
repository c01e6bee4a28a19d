# The shipped sensorless residual (docs/sensorless-learning.md, "The shipped sensorless residual").
# `delta-gym train --algo sac --recipe sensorless` reads this file.
# The asymmetric SAC of sac_asymmetric.yml: the actor sees what a device without a force sensor knows
# (encoders, commands, the virtual force sensor's estimate), the critics also the true hand force,
# velocities and the operator's target. The world is the Mix world's free-space kinds (reaches,
# flicks, long reaches, weights 0.5 / 0.25 / 0.25) on the nominal operator and device, with a release
# of the handle in 40 % of the episodes. After a release the step's cost is the handle's speed over
# 5 mm/s, squared (the env's default is 20 mm/s): at that scale a released handle that creeps at
# 10 mm/s costs 4 per step, far more than a held hand's squared force error (0.1-0.3 N^2), and the
# policy learns to leave it still.
# The residual adds to the calibrated compensator, behind the device's gates: the contact gate (kept
# out of the observation), the soft boundary, and a hand gate that starts every episode released,
# releases when the virtual force sensor's estimate stays below 0.4 N for 86 ms and does not read
# the residual's own push as a hand.
DeltaHapticMix-v0: &sensorless
  n_timesteps: 300000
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
  env_kwargs:
    compensator: calibrated
    observer: true
    randomize: false
    release_speed_scale_mps: 0.005
    contact_gate: {observe: false}
    hand_gate: {release_force_n: 0.4, hold_s: 0.086, start_released: true, explain_residual: true}
    soft_boundary: true
    task_kwargs:
      weights: {free: 0.5, flick: 0.25, long: 0.25}
      let_go_probability: 0.4
      arm_ranges: null
  env_wrapper: delta_gym.envs.privileged.PrivilegedObservation
  callback:
    - delta_gym.training.callbacks.ResidualZeroInit: {log_std_init: -2.0, verbose: 1}
    - delta_gym.training.callbacks.HapticMetrics: {eval_freq: 20000}
delta_gym:DeltaHapticMix-v0: *sensorless
