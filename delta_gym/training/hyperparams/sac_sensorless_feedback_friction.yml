# The sensorless residual over observer feedback for a device whose friction is not known exactly
# (docs/sensorless-learning.md, "Trained on devices with less friction").
# `delta-gym train --algo sac --recipe sensorless-feedback-friction` reads this file.
# The `sensorless-feedback` recipe (sac_sensorless_feedback.yml) with two changes: the virtual force
# sensor's model holds 0.75 of the identified friction (observer_friction_scale, which travels with the
# policy), and every episode draws the device's Coulomb friction, motor and bearing, from x0.7 to x1.05
# of the nominal one (the rest of the device stays nominal). A released handle on a device with less
# friction than the model's then costs in training what it costs on such a device.
DeltaHapticMix-v0: &sensorless_feedback_friction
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
    residual_law: force-feedback-observer
    observer: true
    observer_friction_scale: 0.75
    randomize: {motor_coulomb_nm: [0.7, 1.05], bearing_coulomb_nm: [0.7, 1.05]}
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
delta_gym:DeltaHapticMix-v0: *sensorless_feedback_friction
