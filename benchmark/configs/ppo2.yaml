# The default PPO configuration ``ppo2``.  The paper fixes the policy network and the budget, and
# says "remaining parameters were chosen in accordance with [26]": its reference for PPO as the
# libraries of 2019-2020 implemented it.  We read that as the defaults of stable-baselines 2.x
# ``PPO2`` (the OpenAI-baselines PPO2 port, the common Python PPO when the paper was written;
# stable-baselines3 1.0 came in 2021), mapped onto stable-baselines3's PPO.  The choice was made
# from that reading before any of its runs; ``sb3.yaml`` keeps stable-baselines3's defaults as the
# named alternative, and REPORT.md sets every claim's verdict under both side by side.

policy:
  net_arch: [32, 32]     # paper IV: two layers of 32 neurons ...
  activation: tanh       # ... with tanh activation (also PPO2's MlpPolicy activation); the same shape for the value network
  ortho_init: true       # PPO2 initialises its layers orthogonally too (gain sqrt(2), 0.01 for the policy head)
  scale_observations: true  # not a library default: each input mapped from its bounds to [-1, 1] inside the policy
                            # (networks.BoundsScaler); kept from the sb3 configuration, whose raw-input runs missed the
                            # headline (REPRODUCE.md)
  log_std_init: 0.0      # PPO2's DiagGaussian starts its log std at 0: std 1 in the normalised action space
ppo:
  n_steps: 128           # PPO2 n_steps=128: 79 policy updates (SB3 completes the last rollout: 79 x 128 = 10,112 steps)
  batch_size: 32         # PPO2 nminibatches=4: 128 / 4 = 32 samples per minibatch
  n_epochs: 4            # PPO2 noptepochs=4
  learning_rate: 0.00025 # PPO2 learning_rate=2.5e-4 (Adam; eps 1e-5 in both libraries)
  gamma: 0.99            # PPO2 gamma=0.99
  gae_lambda: 0.95       # PPO2 lam=0.95
  clip_range: 0.2        # PPO2 cliprange=0.2
  clip_range_vf: 0.2     # PPO2 cliprange_vf=None, which clips the value function with cliprange
  ent_coef: 0.01         # PPO2 ent_coef=0.01
  vf_coef: 0.5           # PPO2 vf_coef=0.5
  max_grad_norm: 0.5     # PPO2 max_grad_norm=0.5
env:
  control_period: 0.3    # s of physics per action; the scripted Table I climbs take 32-45 actions (paper: ~40 steps per episode)
  max_steps: 100         # paper IV: an episode ends after at most 100 time steps
test:
  first_update: 1        # paper IV: test after the first policy update ...
  every_updates: 8       # ... and then every 8 policy updates: 10 rounds up to update 73, as Fig. 5b shows (and one after the last)
evaluation:
  grid: 4                # each final policy, deterministic, on Table I and a held-out 4 x 4 grid of staircases, in every engine
