# td3, tuned by `stairbench tune --learner td3 --trials 20 --steps 10000` (2 training seeds from 90000, mujoco): trial 12 of 20, mean R(tau) 0.953 on tuning staircases 0-19.
# Every value marked 'trial N' was chosen by the study; the rest are the learner's default configuration's.
learner: td3
policy:
  net_arch: [32, 32]
  activation: tanh
  scale_observations: true
  critic_net_arch: [400, 300]  # trial 12
td3:
  learning_rate: 4.6969792248151865e-05  # trial 12
  buffer_size: 100000  # trial 12
  learning_starts: 100
  batch_size: 512  # trial 12
  tau: 0.02  # trial 12
  gamma: 0.999  # trial 12
  train_freq: 256  # trial 12
  gradient_steps: 256  # trial 12
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
env:
  control_period: 0.3
  max_steps: 100
test:
  first_timestep: 128
  every_timesteps: 1024
evaluation:
  grid: 4
