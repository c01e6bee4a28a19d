# The force-sensor residual learned as the sensorless one (docs/sensorless-learning.md, "The force-sensor
# residual with an asymmetric critic"). `delta-gym train --algo sac --recipe forcesensor-asymmetric`
# reads this file.
# The `sensorless` recipe (sac_sensorless.yml) with a force sensor in the handle: the actor also reads
# the sensor, an ATI Nano17 with its noise, per-episode offset, bandwidth and resolution
# (force_sensor_model: nano17); the critics read the exact hand force, as in the sensorless recipe. The
# hand gate reads the sensor: it releases when the reading stays below 0.1 N (three times the sensor's
# typical offset) for 20 ms. Same world: the Mix world's free-space kinds on the nominal operator and
# device, a release of the handle in 40 % of the episodes, the calibrated compensator, the contact gate
# and the soft boundary.
DeltaHapticMix-v0: &forcesensor_asymmetric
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
delta_gym:DeltaHapticMix-v0: *forcesensor_asymmetric
