"""How hard the task is for a backend and robot model, measured without training anything.

``stairbench calibrate --backend B [--task T]`` runs four probes, and the task's own (its
``Task.calibration`` module: descent's is :mod:`stairbench.benchmark.tasks.descent_calibration`), and
reports the figures that the paper's task-difficulty anchors are checked against (REPRODUCE.md, "Calibration"):

==================  ==================================================================================
probe               what it runs
==================  ==================================================================================
untrained           the learner's initial behaviour (its ``explore``; PPO's: actions ~ N(0, 1) in the
                    normalised action space, clipped to [-1, 1]; SAC's and TD3's: uniform), on ``episodes``
                    generator staircases (``stair`` "generator"); episode ``i`` is staircase seed
                    ``seed + i``, by default 1000-1499, and again on the staircase seeds 0-99 on
                    which the robot model was swept (``stair`` "tuning")
mid-posture         action 0 (both flippers at the middle of [psi_min, psi_max]) on the generator staircases
scripted            the task's scripted rule on the Table I staircases and on the held-out grid
postures            every posture of a 5 x 5 grid over [psi_min, psi_max]^2, held fixed, on Table I
==================  ==================================================================================

Rows are tidy (``backend, probe, stair, episode, metric, value``), one per episode and metric, so a
sweep of model parameters is a concatenation of calibrations.  The anchors are judged on the
generator staircases, which are disjoint from the tuning seeds; ``summarise`` gives every success
rate a 95% Wilson interval and every mean return a 95% bootstrap interval, the episode (one
staircase, one seeded policy) being the unit.
"""

from __future__ import annotations

import functools
import importlib
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd
from tqdm import tqdm

from stairbench.benchmark.env import TraversalEnv
from stairbench.benchmark.learners import DEFAULT_LEARNER, get_learner
from stairbench.benchmark.stats import mean_ci, wilson
from stairbench.benchmark.tasks import DEFAULT_TASK, get_task
from stairbench.core.spec import DEFAULT_ROBOT, RobotSpec, StairSpec, held_out_stairs, table_one

COLUMNS = ["backend", "probe", "stair", "episode", "metric", "value"]
METRICS = ("return", "success", "length", "progress")
POSTURES = 5
EPISODES = 500  # a 15% rate is then known to about +-3 points (Wilson, 95%)
SEED = 1000  # the first held-out staircase seed
TUNING_SEEDS = range(100)  # the staircase seeds the robot model's settings were swept on


@dataclass(frozen=True)
class Episode:
    """One calibration episode: which probe, on which staircase, with which policy."""

    probe: str
    stair_name: str
    index: int
    stair: StairSpec | None  # None: the generator, seeded with ``seed``
    seed: int
    policy: Callable[[np.ndarray, TraversalEnv, np.random.Generator], np.ndarray]  # -> normalised action


def untrained_policy(explore):
    """A probe policy from a learner's ``explore(rng) -> action``."""

    def policy(obs, env, rng) -> np.ndarray:
        return explore(rng)

    return policy


def mid_posture(obs, env, rng) -> np.ndarray:
    return np.zeros(2)


def fixed_posture(front: float, rear: float):
    def policy(obs, env, rng) -> np.ndarray:
        return env.angles_to_action(np.array([front, rear]))

    return policy


def scripted(obs, env, rng) -> np.ndarray:
    return scripted_rule(env.task.name, env.robot)(obs, env)


@functools.cache
def scripted_rule(task: str, robot: RobotSpec):
    """The task's scripted rule for ``robot``, made once (``Task.scripted``)."""
    return get_task(task).scripted(robot)


def posture_angles(robot: RobotSpec) -> np.ndarray:
    """The POSTURES angles over [psi_min, psi_max] of each flipper; posture k is (front k // POSTURES,
    rear k % POSTURES)."""
    return np.linspace(robot.psi_min, robot.psi_max, POSTURES)


def posture_episodes(robot: RobotSpec, probe: str, stairs: list[tuple[str, StairSpec | None, int]]) -> list[Episode]:
    """Every posture of the grid, held fixed, on each (name, stair, seed) of ``stairs``."""
    angles, out, k = posture_angles(robot), [], 0
    for front in angles:
        for rear in angles:
            out += [
                Episode(probe, name, k, stair, seed, fixed_posture(float(front), float(rear)))
                for name, stair, seed in stairs
            ]
            k += 1
    return out


def plan(
    episodes: int, seed: int, robot: RobotSpec, grid: int, tuning: bool = True, explore=None, task: str = DEFAULT_TASK
) -> list[Episode]:
    """Every episode the four probes run, in a fixed order, then the task's own (:func:`task_part`);
    ``explore`` is the learner's (default PPO's)."""
    untrained = untrained_policy(explore or get_learner(DEFAULT_LEARNER).explore)
    overlap = set(TUNING_SEEDS) & set(range(seed, seed + episodes))
    if tuning and overlap:
        raise ValueError(
            f"the generator staircases (seeds {seed}-{seed + episodes - 1}) must not overlap the tuning "
            f"seeds {TUNING_SEEDS.start}-{TUNING_SEEDS.stop - 1}; start at seed {TUNING_SEEDS.stop} or later"
        )
    out = [Episode("untrained", "generator", i, None, seed + i, untrained) for i in range(episodes)]
    if tuning:
        out += [Episode("untrained", "tuning", i, None, s, untrained) for i, s in enumerate(TUNING_SEEDS)]
    out += [Episode("mid-posture", "generator", i, None, seed + i, mid_posture) for i in range(episodes)]
    out += [Episode("scripted", name, 0, stair, 0, scripted) for name, stair in table_one(robot).items()]
    out += [
        Episode("scripted", "held-out", i, stair, i, scripted) for i, stair in enumerate(held_out_stairs(grid, robot))
    ]
    out += posture_episodes(robot, "postures", [(name, stair, 0) for name, stair in table_one(robot).items()])
    own = task_part(task)
    return out + (own.probes(robot, grid, tuning) if own else [])


def task_part(task: str):
    """The task's calibration module (``Task.calibration``), or None."""
    name = get_task(task).calibration
    return importlib.import_module(name) if name else None


def run(env: TraversalEnv, ep: Episode, tallies: dict) -> dict:
    """One episode's statistics, and the sum over its steps of each tally (``name -> f(StepMeasures)``)."""
    obs, _ = env.reset(seed=ep.seed, options={"stair": ep.stair})
    rng = np.random.default_rng(ep.seed)
    sums = dict.fromkeys(tallies, 0.0)
    while True:
        obs, _, terminated, truncated, info = env.step(ep.policy(obs, env, rng))
        for name, tally in tallies.items():
            sums[name] += tally(env.measures)
        if terminated or truncated:
            return {**info["episode_stats"], **sums}


def calibrate(
    backend: str,
    episodes: int = EPISODES,
    seed: int = SEED,
    robot: RobotSpec = DEFAULT_ROBOT,
    grid: int = 4,
    progress: bool = True,
    tuning: bool = True,
    explore=None,
    task: str = DEFAULT_TASK,
) -> pd.DataFrame:
    """Tidy rows of every probe for one backend (see the module docstring); ``tuning=False`` leaves
    out the probes on the tuning staircases; ``explore`` is the untrained learner's (default PPO's).
    A task adds its own metrics and per-episode tallies (:func:`task_part`)."""
    if not (isinstance(episodes, int) and episodes >= 1):
        raise ValueError(f"calibrate needs episodes >= 1, got {episodes!r}")
    episodes_plan = plan(episodes, seed, robot, grid, tuning, explore, task)
    env = TraversalEnv(backend=backend, robot=robot, task=task)
    own = task_part(task)
    extra, tallies = (own.METRICS, own.tallies()) if own else ((), {})
    metrics = METRICS + extra + tuple(tallies)
    rows = []
    try:
        for ep in tqdm(episodes_plan, desc=f"calibrate {task} {backend}", unit="episode", disable=not progress):
            stats = run(env, ep, tallies)
            rows += [(backend, ep.probe, ep.stair_name, ep.index, m, float(stats[m])) for m in metrics]
    finally:
        env.close()
    return pd.DataFrame(rows, columns=COLUMNS)


def summarise(rows: pd.DataFrame) -> pd.DataFrame:
    """One line per backend, probe and staircase group: mean return with its 95% bootstrap interval,
    success rate with its 95% Wilson interval, number of successes, mean length, and the episodes
    that 10,000 steps would hold at that length (reported beside the paper's ~250; not for the
    posture grid, whose successes count postures)."""
    wide = rows.pivot_table(index=["backend", "probe", "stair", "episode"], columns="metric", values="value")
    out = []
    for (backend, probe, stair), g in wide.groupby(level=["backend", "probe", "stair"], sort=False):
        successes = int(g.success.sum())
        mean, lo, hi = mean_ci(g["return"].values)
        line = {
            "backend": backend,
            "probe": probe,
            "stair": stair,
            "episodes": len(g),
            "return": mean,
            "return_lo": lo,
            "return_hi": hi,
            "success": successes / len(g),
            "success_lo": wilson(successes, len(g))[0],
            "success_hi": wilson(successes, len(g))[1],
            "successes": successes,
            "length": g.length.mean(),
        }
        line["per 10k steps"] = 10_000 / line["length"] if probe != "postures" else math.nan
        if "peak_pitch_rate" in g:
            peak, peak_lo, peak_hi = mean_ci(g.peak_pitch_rate.values)
            line.update(
                {
                    "peak pitch rate": peak,
                    "peak_lo": peak_lo,
                    "peak_hi": peak_hi,
                    "tip-overs": int(g.tipped_over.sum()),
                    "stalls": int(((g.success == 0) & (g.tipped_over == 0)).sum()),
                }
            )
        out.append(line)
    order = {"untrained": 0, "mid-posture": 1, "scripted": 2, "flat": 3, "postures": 4}
    table = pd.DataFrame(out)
    return table.sort_values(
        ["backend", "probe"], key=lambda c: c.map(order) if c.name == "probe" else c, kind="stable"
    ).reset_index(drop=True)
