"""The learner registry: every algorithm that can train a policy under the paper's protocol.

A learner is a name, its configurations, and two functions:

* ``train(env, protocol, config, seed) -> policy`` learns on ``env`` until ``protocol.budget``
  environment steps are spent and returns the final policy.  ``protocol``
  (:class:`stairbench.benchmark.learners.protocol.Protocol`) records every learning episode and runs
  the test rounds at fixed time steps; the learner reports each step to it
  (:meth:`~Protocol.after_step`), offers it the current policy between updates
  (:meth:`~Protocol.between_updates`), and ends with :meth:`~Protocol.finish`.
* ``build_policy(config, observation_space, action_space) -> policy``: the untrained network the
  config describes, into which a stored policy's tensors are read back (never un-pickled).

A policy is a ``torch.nn.Module`` with ``predict(obs, deterministic=True) -> (action, state)``, as
stable-baselines3's policies have.  ``explore(rng) -> action`` is what the learner does before it
has learned anything, which ``stairbench calibrate --learner`` measures.

The built-in learners are ``ppo`` (configurations ``ppo2``, the default, and ``sb3``), ``sac`` and
``td3`` (:mod:`stairbench.benchmark.learners.sb3`); plugins add more through the entry-point group
``stairbench.learners`` or ``--plugin`` (see ``examples/stairbench-cem``).
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from stairbench.core.entry_points import load_entry_points
from stairbench.core.registry import Registry, check_name

DEFAULT_LEARNER = "ppo"


def uniform_actions(rng: np.random.Generator) -> np.ndarray:
    """Uniform over the normalised action box, as off-policy learners act before ``learning_starts``."""
    return rng.uniform(-1.0, 1.0, size=2)


@dataclass(frozen=True)
class Learner:
    """A registered learner (see the module docstring)."""

    name: str
    train: Callable
    build_policy: Callable
    configs: dict[str, dict] = field(default_factory=dict)
    default_config: str = ""  # register_learner makes it the first configuration's name when none is given
    explore: Callable[[np.random.Generator], np.ndarray] = uniform_actions
    # steps past the budget its last rollout may take, (config, budget) -> int: PPO collects whole rollouts
    overshoot: Callable[[dict, int], int] = lambda config, budget: 0

    @property
    def module(self) -> str:
        """The module that registered it, which names the package a clash or a listing points to."""
        return self.train.__module__

    def config(self, name: str | None = None) -> dict:
        """A deep copy of one of the learner's configurations (default: its default one): a run may
        fill in its own ``evaluation`` section without touching the registered one."""
        name = name or self.default_config
        if name not in self.configs:
            raise ValueError(
                f"learner {self.name!r} has no configuration {name!r}; its configurations: {sorted(self.configs)}"
            )
        return copy.deepcopy(self.configs[name])


# a learner is its train function: re-registering it with other configurations is a clash
LEARNERS: Registry[Learner] = Registry("learner", identity=lambda learner: learner.train)


def register_learner(
    name: str,
    *,
    configs: dict[str, dict],
    build_policy: Callable,
    default_config: str | None = None,
    explore: Callable = uniform_actions,
    overshoot: Callable[[dict, int], int] | None = None,
):
    """Function decorator: make ``train`` available to the runner under ``name``.

    ``configs`` maps configuration names to config mappings (the sections are checked, see
    ``check_config``); ``default_config`` defaults to the first; ``overshoot(config, budget)``, the
    steps past the budget a learner's last rollout may take (default none).
    """
    check_name("learner", name)
    if not configs:
        raise ValueError(f"learner {name!r} needs at least one configuration")
    for config_name, config in configs.items():
        check_config(name, config_name, config)

    def decorate(train: Callable) -> Callable:
        learner = Learner(
            name,
            train,
            build_policy,
            dict(configs),
            default_config or next(iter(configs)),
            explore,
            overshoot or (lambda config, budget: 0),
        )
        LEARNERS.add(name, learner, learner.module)
        return train

    return decorate


# A learner's configuration, checked when it is registered or read (README, "Adding a learner"):
#
# ==============  ==========  ================================================================
# section         required    what it holds
# ==============  ==========  ================================================================
# <learner>       yes         the learner's hyperparameters, a mapping it reads itself
# env             yes         the env's episode: control_period (s, > 0), max_steps (>= 1)
# test            yes         the protocol's test schedule (check_schedule)
# evaluation      yes         grid: the held-out grid's side (even, >= 2); backends: engines
# policy          no          the policy network's shape, which the learner's build_policy reads
# ==============  ==========  ================================================================
REQUIRED_SECTIONS = ("env", "test", "evaluation")
OPTIONAL_SECTIONS = ("policy",)
ENV_KEYS = {"control_period": float, "max_steps": int}


def check_config(learner: str, name: str, config: dict) -> None:
    """A configuration has every section a run reads and no other, each of the form it must have."""
    where = f"configuration {name!r} of learner {learner!r}"
    if not isinstance(config, dict):
        raise ValueError(f"{where} must be a mapping of sections, got {type(config).__name__}")
    sections = set(config) - {"name", "learner"}
    allowed = {learner, *REQUIRED_SECTIONS, *OPTIONAL_SECTIONS}
    missing = [s for s in (learner, *REQUIRED_SECTIONS) if s not in sections]
    unknown = sorted(sections - allowed)
    if missing or unknown:
        raise ValueError(
            f"{where}: "
            + "; ".join(
                ([f"missing section(s) {', '.join(missing)}"] if missing else [])
                + ([f"unknown section(s) {', '.join(unknown)}"] if unknown else [])
            )
            + f"; the sections are {learner} (its hyperparameters), {', '.join(REQUIRED_SECTIONS)} and optionally "
            + ", ".join(OPTIONAL_SECTIONS)
        )
    for section in (learner, *REQUIRED_SECTIONS, *OPTIONAL_SECTIONS):
        if section in config and not isinstance(config[section], dict):
            raise ValueError(f"{where}: its section {section} must be a mapping, got {type(config[section]).__name__}")
    check_env_section(config["env"], where)
    check_schedule(config["test"], where)
    check_evaluation(config["evaluation"], where)


def check_env_section(env: dict, where: str) -> None:
    unknown = sorted(set(env) - set(ENV_KEYS))
    if unknown:
        raise ValueError(
            f"{where}: its env section has unknown key(s) {', '.join(unknown)}; valid: {', '.join(ENV_KEYS)}"
        )
    for key, kind in ENV_KEYS.items():
        value = env.get(key)
        if value is not None and (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or (kind is int and not float(value).is_integer())
            or not value > 0
        ):
            raise ValueError(
                f"{where}: env.{key} must be a number > 0{' and whole' if kind is int else ''}, got {value!r}"
            )


def check_evaluation(evaluation: dict, where: str) -> None:
    unknown = sorted(set(evaluation) - {"grid", "backends"})
    grid = evaluation.get("grid")
    if unknown or not (isinstance(grid, int) and not isinstance(grid, bool) and grid >= 2 and grid % 2 == 0):
        raise ValueError(
            f"{where}: its evaluation section must be {{grid: an even whole number >= 2, and "
            f"optionally backends: [engines]}}, got {evaluation!r}"
        )


SCHEDULES = ({"first_timestep", "every_timesteps"}, {"first_update", "every_updates"})


def check_schedule(test: dict, where: str) -> None:
    """A ``test`` section names exactly one schedule, of positive whole numbers."""
    keys = set(test) if isinstance(test, dict) else set()
    if keys not in SCHEDULES or not all(
        isinstance(test[k], int) and not isinstance(test[k], bool) and test[k] >= 1 for k in keys
    ):
        raise ValueError(
            f"{where}: its test section must be {{first_timestep, every_timesteps}} or "
            f"{{first_update, every_updates}}, whole numbers >= 1; got {test!r}"
        )


def get_learner(name: str) -> Learner:
    return LEARNERS[name]


from stairbench.benchmark.learners import sb3 as _sb3  # noqa: E402,F401  (registers ppo, sac and td3)

load_entry_points("stairbench.learners")
