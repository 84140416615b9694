"""The task registry: each stair-traversal task is one declared :class:`Task`, in the style of
dm_control's suite.  The env, the runner, the calibration and the analysis read everything that
differs between tasks from here; ascent (the paper's) and descent (its follow-up's) are the two
built-in registrations, and a plugin adds one through the entry-point group ``stairbench.tasks``
or ``--plugin``, as it adds a reward.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from stairbench.core.registry import Registry, caller_module
from stairbench.core.spec import RobotSpec, StairSpec

DEFAULT_TASK = "ascent"
# the paper's six conditions: its three rewards without noise, the default reward under its three noise levels
PAPER_CONDITIONS = ("default-none", "nesm-none", "sp-none", "default-low", "default-medium", "default-high")
# what a run of every task records of each episode (``TraversalEnv``'s ``episode_stats``)
EPISODE_METRICS = (
    "return",
    "instability",
    "instability_chassis",
    "projection",
    "projection_incline",
    "success",
    "length",
    "progress",
)


@dataclass(frozen=True)
class Task:
    """One stair-traversal task.

    ==================  =======================================================================
    field               meaning
    ==================  =======================================================================
    name                the registered name; ``--task`` and the run path's first part
    env_id              its Gymnasium id, with the version (``StairClimb-v1``)
    descending          whether the staircase is descended (``StairSpec.descending``)
    observation_bounds  ``robot -> (low, high)`` of (p_x, p_y, phi_front, phi_rear)
    succeeded           ``(layout, chassis, footprint, backend, motion) -> bool``, tip-overs aside:
                        the success rule, asked after every step
    scripted            ``robot -> controller``: the task's hand-written rule for that robot
                        (a ``RobotSpec``), called as ``controller(obs, env) -> action``
    conditions          the task's ``paper`` grid, as condition names (``default-none``)
    rewards             the rewards a learner other than PPO trains on, beyond the paper's three
    metrics             episode statistics its runs record beyond ``EPISODE_METRICS``
    reads_motion        whether anything of the task reads the chassis's motion (its success
                        rule, rewards or metrics); only then does the engine feed the IMU, and
                        ``info`` carry the pitch rate
    calibration         the module of the task's part of ``stairbench calibrate``, or None; it
                        imports the calibration, so it is named here and imported there (as
                        Gymnasium names an env's entry point).  It defines ``probes(robot, grid,
                        tuning) -> [calibrate.Episode]``, ``METRICS`` (episode statistics recorded
                        beyond ascent's), ``tallies() -> {name: f(StepMeasures)}`` (summed over
                        each episode) and ``checks(rows, robot) -> {suffix: DataFrame}`` (the
                        declared checks, written beside the rows)
    analysis            the module of the task's part of ``stairbench analyze``, or None (the
                        paper's figures and claims, and a short section); named, as
                        ``calibration`` is, since the analysis is above the task.  Its
                        ``ANALYSIS`` (``analysis.pipeline.TaskAnalysis``) declares what the
                        task's analysis does beyond every task's steps
    ==================  =======================================================================
    """

    name: str
    env_id: str
    descending: bool
    observation_bounds: Callable[[RobotSpec], tuple[np.ndarray, np.ndarray]]
    succeeded: Callable[..., bool]
    scripted: Callable[[RobotSpec], Callable]
    conditions: tuple[str, ...] = PAPER_CONDITIONS
    rewards: tuple[str, ...] = ()
    metrics: tuple[str, ...] = ()
    reads_motion: bool = False
    calibration: str | None = None
    analysis: str | None = None

    @property
    def episode_metrics(self) -> tuple[str, ...]:
        return EPISODE_METRICS + self.metrics

    @property
    def path_prefix(self) -> str:
        """A run's path begins with it: nothing for ascent (the paper's tree), ``<name>/`` otherwise."""
        return "" if self.name == DEFAULT_TASK else f"{self.name}/"

    def hash_payload(self) -> dict:
        """What the task adds to a run's hashed config: nothing for ascent, so that the paper's runs
        keep their hashes; otherwise its name.  (A run of an older version of the env is run again
        whatever its hash: the runner compares the manifest's ``env_id``.)"""
        return {} if self.name == DEFAULT_TASK else {"task": self.name}

    def stair(self, stair: StairSpec) -> StairSpec:
        """``stair`` as this task traverses it: the generator, Table I and the held-out grid give one
        set of staircases, climbed or descended."""
        return stair if stair.descending == self.descending else replace(stair, descending=self.descending)


TASKS: Registry[Task] = Registry("task")


def calibration_stem(backend: str, task: str = DEFAULT_TASK, robot: str = "default", learner: str = "ppo") -> str:
    """The name of ``stairbench calibrate``'s files, ``<backend>[-<task>][-<robot>][-<learner>]``,
    each part left out at its default (ascent, the default robot, PPO), so that the default
    robot's files keep their names; the analysis reads them by it."""
    parts = [backend] + [
        p for p, default in ((task, DEFAULT_TASK), (robot, "default"), (learner, "ppo")) if p != default
    ]
    return "-".join(parts)


def register_task(task: Task) -> Task:
    """Make ``task`` available under its name, and its Gymnasium id (``gym.make(task.env_id)``)."""
    import gymnasium as gym

    if not isinstance(task, Task):
        raise ValueError(f"register_task takes a Task, got {type(task).__name__}")
    TASKS.add(task.name, task, caller_module())
    if task.env_id not in gym.registry:
        gym.register(id=task.env_id, entry_point="stairbench.benchmark.env:TraversalEnv", kwargs={"task": task.name})
    return task


def get_task(name: str) -> Task:
    return TASKS[name]


def task_names() -> list[str]:
    return list(TASKS)


from stairbench.benchmark.tasks import ascent as _ascent  # noqa: E402,F401  (registers ascent)
from stairbench.benchmark.tasks import descent as _descent  # noqa: E402,F401  (registers descent)
from stairbench.core.entry_points import load_entry_points  # noqa: E402

load_entry_points("stairbench.tasks")
