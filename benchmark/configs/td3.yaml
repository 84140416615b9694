# The TD3 configuration ``td3`` (``stairbench run --learner td3``): stable-baselines3 2.x's defaults
# for TD3, each written out, with the paper's network.  The rule, fixed before any of its runs: a
# default stays unless it cannot work within the paper's 10,000 steps; none had to change.  SB3's
# TD3 adds no exploration noise by default (action_noise None; the TD3 paper uses N(0, 0.1)): after
# the 100 random steps it explores only through its changing deterministic actor.  That default can
# work in 10,000 steps (a probe climbed Table I with it), so it stays, and REPRODUCE.md names it.

policy:
  net_arch: [32, 32]        # paper IV: two layers of 32 neurons, for the actor and for each critic
  activation: tanh          # paper IV: tanh activation (SB3's TD3 default is ReLU)
  scale_observations: true  # each input mapped from its bounds to [-1, 1] inside the policy, as every PPO
                            # configuration here does (networks.BoundsScaler)
td3:
  learning_rate: 0.001      # SB3 default (Adam, actor and critics)
  buffer_size: 1000000      # SB3 default; a run's 10,000 steps never fill it
  learning_starts: 100      # SB3 default: uniform random actions for the first 100 steps
  batch_size: 256           # SB3 default
  tau: 0.005                # SB3 default: Polyak factor of the target networks
  gamma: 0.99               # SB3 default; episodes last <= 100 steps
  train_freq: 1             # SB3 default: one critic step after every environment step ...
  gradient_steps: 1         # ... SB3 default
  policy_delay: 2           # SB3 default: the actor and the targets are updated every 2 critic steps
  target_policy_noise: 0.2  # SB3 default: target policy smoothing ...
  target_noise_clip: 0.5    # ... SB3 default
env:
  control_period: 0.3       # as every configuration: s of physics per action
  max_steps: 100            # paper IV: an episode ends after at most 100 time steps
test:
  first_timestep: 128       # the protocol's test rounds, the ppo2 schedule's time steps: after 128 steps ...
  every_timesteps: 1024     # ... then every 1,024 (10 rounds up to 9,344), and one after the last step
evaluation:
  grid: 4                   # each final policy, deterministic, on Table I and a held-out 4 x 4 grid, in every engine
