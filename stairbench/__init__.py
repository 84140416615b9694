"""stairbench: the stair-climbing task of Mitriakov et al. (FUZZ-IEEE 2020) in MuJoCo, PyBullet and DART.

Importing the package registers every task's Gymnasium id: ``StairClimb-v1`` (the paper's ascent)
and ``StairDescent-v1`` (``gym.make("StairDescent-v1", backend="mujoco")``; rl-zoo3:
``--gym-packages stairbench``).  Its parts:

==========================  ==========================================================================
``stairbench.core``         the spec, the one registry type, the plugins' entry points, provenance
``stairbench.benchmark``    the tasks, the env, rewards' and noise's inputs, training, the runner, the run store
``stairbench.backends``     the physics engines behind one interface, and their registry
``stairbench.rewards``      the reward registry and the paper's three rewards
``stairbench.analysis``     tables, figures, claims and comparisons from a result tree
``stairbench.cli``          the ``stairbench`` command
==========================  ==========================================================================
"""

from stairbench.benchmark import tasks as _tasks  # noqa: F401  (registers every task and its Gymnasium id)
