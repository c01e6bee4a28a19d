# TD3 hyperparameters in the rl-baselines3-zoo format (Johannink et al. 2019 trained residuals with
# TD3); see sac.yml for the residual practice. Every id is listed with and without `delta_gym:`.
DeltaHaptic-v0: &td3
  n_timesteps: 180000
  n_envs: 2
  normalize: {norm_obs: true, norm_reward: false, clip_obs: 10.0}
  policy: MlpPolicy
  learning_rate: 0.0003
  buffer_size: 300000
  batch_size: 256
  learning_starts: 500
  gamma: 0.9
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.05
  policy_kwargs: {net_arch: [128, 128]}
  env_kwargs: {}
  env_wrapper: null  # e.g. a gymnasium wrapper's dotted name, or [{name: kwargs}, ...]
  # frame_stack: 2   # the zoo's observation stacking; not set: the benchmark feeds single observations
  callback:
    - delta_gym.training.callbacks.ResidualZeroInit: {verbose: 1}
    - delta_gym.training.callbacks.HapticMetrics: {eval_freq: 20000}
DeltaHapticWall-v0: *td3
DeltaHapticHold-v0: *td3
DeltaHapticRandomized-v0: *td3
DeltaHapticMix-v0: *td3
delta_gym:DeltaHaptic-v0: *td3
delta_gym:DeltaHapticWall-v0: *td3
delta_gym:DeltaHapticHold-v0: *td3
delta_gym:DeltaHapticRandomized-v0: *td3
delta_gym:DeltaHapticMix-v0: *td3
