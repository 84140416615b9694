# The SAC configuration ``sac`` (``stairbench run --learner sac``): stable-baselines3 2.x's defaults
# for SAC, each written out, with the paper's network.  The rule, fixed before any of its runs: a
# default stays unless it cannot work within the paper's 10,000 steps; none had to change
# (``learning_starts`` is 1% of the budget, and the buffer holds every step of a run).

policy:
  net_arch: [32, 32]        # paper IV: two layers of 32 neurons, for the actor and for each critic
  activation: tanh          # paper IV: tanh activation (SB3's SAC default is ReLU)
  scale_observations: true  # each input mapped from its bounds to [-1, 1] inside the policy, as every PPO
                            # configuration here does (networks.BoundsScaler)
sac:
  learning_rate: 0.0003     # SB3 default (Adam, for actor, critics and the entropy coefficient)
  buffer_size: 1000000      # SB3 default; a run's 10,000 steps never fill it
  learning_starts: 100      # SB3 default: uniform random actions for the first 100 steps
  batch_size: 256           # SB3 default
  tau: 0.005                # SB3 default: Polyak factor of the target critics
  gamma: 0.99               # SB3 default; episodes last <= 100 steps
  train_freq: 1             # SB3 default: one gradient step after every environment step ...
  gradient_steps: 1         # ... SB3 default
  ent_coef: auto            # SB3 default: the entropy coefficient is learnt, starting at 1
  target_entropy: auto      # SB3 default: -dim(action) = -2
  target_update_interval: 1 # SB3 default
env:
  control_period: 0.3       # as every configuration: s of physics per action
  max_steps: 100            # paper IV: an episode ends after at most 100 time steps
test:
  first_timestep: 128       # the protocol's test rounds, the ppo2 schedule's time steps: after 128 steps ...
  every_timesteps: 1024     # ... then every 1,024 (10 rounds up to 9,344), and one after the last step
evaluation:
  grid: 4                   # each final policy, deterministic, on Table I and a held-out 4 x 4 grid, in every engine
