# The alternative PPO configuration ``sb3`` (``stairbench run --config sb3``): stable-baselines3's
# defaults where the paper is silent.  The package's default is ``ppo2.yaml``, the PPO of the
# paper's time; the results of this one are stored in results/variants/ppo-sb3/.  Each value is
# SB3's default unless its reason says otherwise.

policy:
  net_arch: [32, 32]     # paper IV: two layers of 32 neurons ...
  activation: tanh       # ... with tanh activation; the same shape for the value network
  ortho_init: true       # SB3 default
  scale_observations: true  # not SB3's default: each input mapped from its bounds to [-1, 1] inside the policy;
                            # with raw inputs (p_y spans 0.64 m, the angles 2.7 rad) the final test target was
                            # met in 1 of 3 MuJoCo and 0 of 3 PyBullet seeds (REPRODUCE.md, headline)
  log_std_init: 0.0      # SB3 default: the Gaussian's std starts at 1 in the normalised action space
ppo:
  n_steps: 144           # 10,000 / 144 = 70 policy updates: the paper reports ~60 updates in 200 episodes
  batch_size: 48         # divides n_steps: 3 minibatches per epoch
  n_epochs: 10           # SB3 default
  learning_rate: 0.0003  # SB3 default (Adam)
  gamma: 0.99            # SB3 default; episodes last <= 100 steps, so the horizon is barely discounted
  gae_lambda: 0.95       # SB3 default
  clip_range: 0.2        # SB3 default, the PPO paper's epsilon
  ent_coef: 0.0          # SB3 default
  vf_coef: 0.5           # SB3 default
  max_grad_norm: 0.5     # SB3 default
env:
  control_period: 0.3    # s of physics per action; the scripted Table I climbs take 32-45 actions (paper: ~40 steps per episode)
  max_steps: 100         # paper IV: an episode ends after at most 100 time steps
test:
  first_update: 1        # paper IV: test after the first policy update ...
  every_updates: 8       # ... and then every 8 policy updates, on the three Table I staircases
evaluation:
  grid: 4                # each final policy, deterministic, on Table I and a held-out 4 x 4 grid of staircases, in every engine
