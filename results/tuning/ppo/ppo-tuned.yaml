# ppo, tuned by `stairbench tune --learner ppo --trials 20 --steps 10000` (2 training seeds from 90000, mujoco): trial 3 of 20, mean R(tau) 0.937 on tuning staircases 0-19.
# Every value marked 'trial N' was chosen by the study; the rest are the learner's default configuration's.
learner: ppo
policy:
  net_arch: [32, 32]
  activation: tanh
  ortho_init: true
  scale_observations: true
  log_std_init: 0.0
  value_net_arch: [64]  # trial 3
ppo:
  n_steps: 1024  # trial 3
  batch_size: 128  # trial 3
  n_epochs: 10  # trial 3
  learning_rate: 0.0008080083928221193  # trial 3
  gamma: 0.9971629717719701  # trial 3
  gae_lambda: 0.9998850993095113  # trial 3
  clip_range: 0.4  # trial 3
  clip_range_vf: 0.2
  ent_coef: 1.0786196635720312e-08  # trial 3
  vf_coef: 0.5
  max_grad_norm: 0.6792387754890511  # trial 3
env:
  control_period: 0.3
  max_steps: 100
test:
  first_timestep: 128
  every_timesteps: 1024
evaluation:
  grid: 4
