"""The experiment grid, from the registries: conditions (reward x noise), seeds, backends, a
learner, a task and a robot.

The paper's six conditions: the three rewards without noise, and the default reward under the
three noise levels; a task's ``paper`` grid is its own (``Task.conditions``; descent adds its two
rewards).  Any registered reward or noise level joins the grid by name, ``<reward>-<noise>`` (for
example ``sp-low``), or ``<reward>`` for its noiseless condition.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from stairbench import backends
from stairbench.benchmark.learners import DEFAULT_LEARNER, get_learner
from stairbench.benchmark.noise import NOISE_LEVELS
from stairbench.benchmark.tasks import DEFAULT_TASK, TASKS, get_task
from stairbench.core.robots import DEFAULT_ROBOT_NAME, get_robot
from stairbench.rewards import REWARDS


@dataclass(frozen=True, order=True)
class Condition:
    reward: str
    noise: str = "none"

    @property
    def name(self) -> str:
        return f"{self.reward}-{self.noise}"


def parse_condition(name: str) -> Condition:
    """``reward`` or ``reward-noise`` to a Condition, read with the registries so that names may
    hold hyphens: of the ways to split ``name`` into a registered reward and a registered noise
    level, the longest reward wins (``stay-low`` is the reward ``stay-low`` if it is registered,
    else ``stay`` with noise ``low``)."""
    splits = [(name, "none")] + [(name[:i], name[i + 1 :]) for i in range(len(name) - 1, 0, -1) if name[i] == "-"]
    for reward, noise in splits:
        if reward in REWARDS and noise in NOISE_LEVELS:
            return Condition(reward, noise)
    rewards = [r for r, _ in splits if r in REWARDS]
    if not rewards:
        raise ValueError(f"condition {name!r}: no registered reward begins it; valid rewards: {sorted(REWARDS)}")
    noise = name[len(rewards[0]) + 1 :]
    raise ValueError(
        f"condition {name!r}: reward {rewards[0]!r} with unknown noise level {noise!r}; valid noise "
        f"levels: {sorted(NOISE_LEVELS)}"
    )


def resolve_conditions(names: list[str], task: str = DEFAULT_TASK) -> list[Condition]:
    """Expand ``paper`` to the task's grid (``Task.conditions``) and parse the rest; keep order,
    drop repeats."""
    paper = [parse_condition(n) for n in get_task(task).conditions]
    out: list[Condition] = []
    for name in names:
        for cond in paper if name == "paper" else (parse_condition(name),):
            if cond not in out:
                out.append(cond)
    return out


def resolve_backends(names: list[str] | None) -> list[str]:
    """The named backends, or every registered one."""
    if not names:
        return sorted(backends.BACKENDS)
    unknown = [n for n in names if n not in backends.BACKENDS]
    if unknown:
        raise ValueError(f"unknown backend(s) {unknown}; valid backends: {sorted(backends.BACKENDS)}")
    return list(dict.fromkeys(names))


@dataclass(frozen=True)
class RunSpec:
    """One training run: everything that decides its results, so its hash names its config.

    Its path in a results tree is ``backend/condition/seedK`` for the paper's learner, PPO, and
    ``backend/condition/learner/seedK`` for any other, after the task's prefix (``Task.path_prefix``:
    none for ascent, ``descent/`` for descent) and the robot's (none for the default robot,
    ``<robot>/`` for any other).
    """

    backend: str
    condition: Condition
    seed: int
    steps: int
    learner: str = DEFAULT_LEARNER
    task: str = DEFAULT_TASK
    robot: str = DEFAULT_ROBOT_NAME

    @property
    def relpath(self) -> str:
        return run_path(self.backend, self.condition, self.seed, self.learner, self.task, self.robot)


def run_path(
    backend: str,
    condition: Condition,
    seed: int,
    learner: str = DEFAULT_LEARNER,
    task: str = DEFAULT_TASK,
    robot: str = DEFAULT_ROBOT_NAME,
) -> str:
    task_part = get_task(task).path_prefix
    get_robot(robot)
    if robot in TASKS:  # the robot's part would read as a task's
        raise ValueError(f"robot {robot!r} has a task's name; a robot's name must not be one of: {TASKS.listing()}")
    robot_part = "" if robot == DEFAULT_ROBOT_NAME else f"{robot}/"
    learner_part = "" if learner == DEFAULT_LEARNER else f"{learner}/"
    return f"{task_part}{robot_part}{backend}/{condition.name}/{learner_part}seed{seed}"


def grid(
    backend_names: list[str] | None = None,
    conditions: Sequence[str] = ("paper",),
    seeds: int = 3,
    steps: int = 10_000,
    learner: str = DEFAULT_LEARNER,
    task: str = DEFAULT_TASK,
    robot: str = DEFAULT_ROBOT_NAME,
) -> list[RunSpec]:
    get_task(task)
    get_robot(robot)
    if seeds < 1:
        raise ValueError(f"seeds must be >= 1, got {seeds}")
    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps}")
    get_learner(learner)
    return [
        RunSpec(b, c, s, steps, learner, task, robot)
        for b in resolve_backends(list(backend_names or []))
        for c in resolve_conditions(list(conditions), task)
        for s in range(seeds)
    ]


PAPER_CONDITIONS = tuple(resolve_conditions(["paper"]))
