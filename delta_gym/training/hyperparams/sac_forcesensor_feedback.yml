# The force-sensor residual over force feedback at 1 kHz (docs/sensorless-learning.md, "The force-sensor
# residual over force feedback"). `delta-gym train --algo sac --recipe forcesensor-feedback` reads this file.
# The `forcesensor-asymmetric` recipe (sac_forcesensor_asymmetric.yml) with the force-feedback law in the
# servo loop under the residual (residual_law: force-feedback, firmware.force_feedback: J^T (4 F_s) on
# the Nano17's reading, behind the hand gate and the contact gate). Same actor observation (the device's
# and the sensor's), same critics (the exact hand force), same world and gates.
DeltaHapticMix-v0: &forcesensor_feedback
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
    residual_law: force-feedback
    observer: true
    force_sensor: true
    force_sensor_model: nano17
    randomize: false
    release_speed_scale_mps: 0.005
    contact_gate: {observe: false}
    hand_gate: {release_force_n: 0.1, hold_s: 0.02, start_released: true}
    soft_boundary: true
    task_kwargs:
      weights: {free: 0.5, flick: 0.25, long: 0.25}
      let_go_probability: 0.4
      arm_ranges: null
  env_wrapper: delta_gym.envs.privileged.PrivilegedObservation
  callback:
    - delta_gym.training.callbacks.ResidualZeroInit: {log_std_init: -2.0, verbose: 1}
    - delta_gym.training.callbacks.HapticMetrics: {eval_freq: 20000}
delta_gym:DeltaHapticMix-v0: *forcesensor_feedback
