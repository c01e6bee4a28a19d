# The sensorless residual over observer feedback for devices whose friction is identified on each one, told
# that friction (docs/sensorless-learning.md, "Told the identified friction").
# `delta-gym train --algo sac --recipe sensorless-feedback-devices-aware` reads this file.
# The `sensorless-feedback-devices` recipe (sac_sensorless_feedback_devices.yml) with the virtual force
# sensor's friction model in the actor's observation (observe_friction): the deployed residual reads the
# friction identified on its own device, as the virtual force sensor does.
# That recipe is the `sensorless-feedback` one (sac_sensorless_feedback.yml) with every episode on another
# device: its Coulomb friction, motor and bearing, drawn from x0.55 to x1.15 of the nominal one (the rest
# stays nominal), and the virtual force sensor holding that device's friction, as identifying it on the
# device (`delta-gym identify`) gives it (observer_per_device). The deployed controller is run with the
# observer_friction_scale identified on its own device. Tried and not shipped: it is no more transparent
# than without the field, and lets released handles go on more devices.
DeltaHapticMix-v0: &sensorless_feedback_devices_aware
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
    observer_per_device: true
    observe_friction: true
    randomize: {motor_coulomb_nm: [0.55, 1.15], bearing_coulomb_nm: [0.55, 1.15]}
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
delta_gym:DeltaHapticMix-v0: *sensorless_feedback_devices_aware
