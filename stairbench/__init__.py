"""stairbench: the stair-climbing task of Mitriakov et al. (FUZZ-IEEE 2020) in MuJoCo, PyBullet and DART.

Importing the package registers the Gymnasium ids ``StairClimb-v1`` (the paper's ascent) and
``StairDescent-v0`` (``gym.make("StairDescent-v0", backend="mujoco")``; rl-zoo3: ``--gym-packages
stairbench``).  Its parts:

==========================  ==========================================================================
``stairbench.benchmark``    the spec, the env, rewards' and noise's inputs, training, the runner, the run store
``stairbench.backends``     the physics engines behind one interface, and their registry
``stairbench.rewards``      the reward registry and the paper's three rewards
``stairbench.analysis``     tables, figures, claims and comparisons from a result tree
``stairbench.cli``          the ``stairbench`` command
==========================  ==========================================================================
"""

import gymnasium as gym

from stairbench.benchmark import ENV_ID, ENV_IDS

__all__ = ["ENV_ID", "ENV_IDS"]

for _task, _env_id in ENV_IDS.items():
    if _env_id not in gym.registry:
        gym.register(id=_env_id, entry_point="stairbench.benchmark.env:StairClimbEnv", kwargs={"task": _task})
