# sac, tuned by `stairbench tune --learner sac --trials 20 --steps 10000` (2 training seeds from 90000, mujoco): trial 20 of 20, mean R(tau) 0.985 on tuning staircases 0-19.
# Every value marked 'trial N' was chosen by the study; the rest are the learner's default configuration's.
learner: sac
policy:
  net_arch: [32, 32]
  activation: tanh
  scale_observations: true
  critic_net_arch: [400, 300]  # trial 20
sac:
  learning_rate: 0.001030267663736501  # trial 20
  buffer_size: 1000000  # trial 20
  learning_starts: 0  # trial 20
  batch_size: 1024  # trial 20
  tau: 0.02  # trial 20
  gamma: 0.9  # trial 20
  train_freq: 32  # trial 20
  gradient_steps: 32  # trial 20
  ent_coef: auto
  target_entropy: auto
  target_update_interval: 1
env:
  control_period: 0.3
  max_steps: 100
test:
  first_timestep: 128
  every_timesteps: 1024
evaluation:
  grid: 4
