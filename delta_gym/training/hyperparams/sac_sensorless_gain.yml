# A learned 1 kHz law: the policy schedules the gains of observer feedback (docs/sensorless-learning.md,
# "A learned 1 kHz law"). `delta-gym train --algo sac --recipe sensorless-gain` reads this file.
# The `sensorless-feedback-robust` recipe (sac_sensorless_feedback_robust.yml) with the action turned
# from a residual torque into the scales of the law's gain along x, y and z (action_mode: law-gain,
# firmware.force_feedback.law_gain_scales: from 0 at -1 to 2.5 times the law's gain of 2 at +1), and a
# device drawn per episode (randomize: masses, friction, rotor inertia, torque limit:
# envs.randomization.RANDOMIZATION) as well as an operator. Same law, critics, gates, history and
# release cost; the policy starts as the law at its own gain (ResidualZeroInit).
DeltaHapticMix-v0: &sensorless_gain
  n_timesteps: 300000
  n_envs: 2
  normalize: {norm_obs: true, norm_reward: false, clip_obs: 10.0}
  policy: delta_gym.training.asymmetric.AsymmetricSACPolicy
  frame_stack: 4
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
    action_mode: law-gain
    observer: true
    randomize: true
    release_speed_scale_mps: 0.005
    contact_gate: {observe: false}
    hand_gate: {release_force_n: 0.4, hold_s: 0.086, start_released: true, explain_residual: true}
    soft_boundary: true
    task_kwargs:
      weights: {free: 0.5, flick: 0.25, long: 0.25}
      let_go_probability: 0.4
  env_wrapper: delta_gym.envs.privileged.PrivilegedObservation
  callback:
    - delta_gym.training.callbacks.ResidualZeroInit: {log_std_init: -2.0, verbose: 1}
    - delta_gym.training.callbacks.HapticMetrics: {eval_freq: 20000}
delta_gym:DeltaHapticMix-v0: *sensorless_gain
