"""Run trees written without physics, for the tests of the store, the verification and the analysis.

A synthetic run has every file a real run has, in the same format, verified the same way: its
manifest is the runner's own header (config, hash, provenance) and ``write_result`` stores it.
Only the numbers are made up: seeded curves that rise from about 0.5 to about 1, the penalties of
the run's reward, and an untrained policy of the configured network.  So a test of what the
analysis does with a tree costs seconds, and the engines keep their own tests.
"""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np
import pandas as pd

from stairbench.benchmark.conditions import RunSpec, grid
from stairbench.benchmark.evaluation import METRICS, staircases
from stairbench.benchmark.evaluation import to_csv as evaluation_csv
from stairbench.benchmark.policies import POLICY_FILE, build_policy, policy_to_bytes
from stairbench.benchmark.run_config import RunConfig
from stairbench.benchmark.runner import load_config, manifest_header
from stairbench.benchmark.store import write_result
from stairbench.benchmark.tasks import get_task
from stairbench.benchmark.training import COLUMNS
from stairbench.core.robots import get_robot
from stairbench.core.spec import TABLE_I

EPISODES = 40
TEST_ROUNDS = 3
PENALTY = {"nesm": 0.05, "sp": 0.4, "pitch-rate": 0.1, "shock": 0.1}  # the shaped return's cost, per reward
# where learning starts, as measured: the untrained policy climbs about half the way, and descends
# all of it (the calibrations' untrained probes)
UNTRAINED_LEVEL = {"ascent": 0.5, "descent": 1.0}


def run_seed(spec: RunSpec) -> int:
    """Each run its own numbers, the same every time the tree is built."""
    return zlib.crc32(spec.relpath.encode())


def episode_values(rng: np.random.Generator, spec: RunSpec, level: float, metrics: tuple[str, ...]) -> dict:
    """One episode's statistics around a learning ``level`` in [0, 1]."""
    progress = float(np.clip(level + rng.normal(0, 0.08), 0.0, 1.0))
    success = progress > 0.97
    values = {
        "progress": 1.0 if success else progress,
        "success": float(success),
        "length": float(rng.integers(30, 70)),
        "instability": float(abs(rng.normal(0.004, 0.002))),
        "instability_chassis": float(abs(rng.normal(0.004, 0.002))),
        "projection": float(np.clip(rng.normal(0.93, 0.02), 0, 1)),
        "projection_incline": float(np.clip(rng.normal(0.96, 0.02), 0, 1)),
        "peak_pitch_rate": float(abs(rng.normal(2.5, 0.5))),
        "peak_pitch_rate_x": float(rng.uniform(0, 2)),
        "peak_vertical_accel": float(abs(rng.normal(9, 2))),
        "tipped_over": 0.0,
    }
    values["return"] = values["progress"] - PENALTY.get(spec.condition.reward, 0.0) * rng.uniform(0.5, 1.5)
    return {m: values[m] for m in metrics}


def learning_rows(rng: np.random.Generator, spec: RunSpec) -> list[tuple]:
    c, metrics = spec.condition, get_task(spec.task).episode_metrics
    start = UNTRAINED_LEVEL.get(spec.task, 0.5)
    rows, step = [], 0
    for episode in range(EPISODES):
        step += spec.steps // EPISODES
        stats = episode_values(rng, spec, start + (1 - start) * episode / EPISODES, metrics)
        stats |= {"stair_rise": float(rng.uniform(0.21, 0.33)), "stair_angle": float(rng.uniform(0.35, 0.7))}
        head = (spec.backend, c.reward, c.noise, spec.seed, "learn", "random", episode)
        rows += [(*head, step // 128, step, m, v) for m, v in stats.items()]
    for k in range(TEST_ROUNDS):
        update = 1 + 8 * k
        for stair in TABLE_I:
            stats = episode_values(rng, spec, 0.6 + 0.4 * k / (TEST_ROUNDS - 1), metrics)
            head = (spec.backend, c.reward, c.noise, spec.seed, "test", stair, k)
            rows += [(*head, update, 128 * update, m, v) for m, v in stats.items()]
    return rows


def evaluation_rows(rng: np.random.Generator, spec: RunSpec, grid_side: int, test_backends: list[str]) -> list:
    c, metrics = spec.condition, METRICS + get_task(spec.task).metrics
    rows = []
    for test_backend in test_backends:
        for group, name, stair in staircases(grid_side, get_robot(spec.robot)):
            stats = episode_values(rng, spec, 0.9, metrics)
            head = (spec.backend, c.reward, c.noise, spec.seed, test_backend, group, name, stair.rise)
            rows += [(*head, float(np.degrees(stair.angle)), m, float(stats[m])) for m in metrics]
    return rows


def synthetic_result(spec: RunSpec, config: RunConfig, test_backends: list[str]) -> dict:
    """What the runner would return for ``spec``, with made-up numbers (see the module docstring)."""
    rng = np.random.default_rng(run_seed(spec))
    manifest = manifest_header(spec, config)
    rows = learning_rows(rng, spec)
    evaluation = evaluation_rows(rng, spec, config.evaluation.grid, test_backends)
    final = [v for *_, phase, stair, k, _u, _t, m, v in rows if phase == "test" and m == "progress"][-len(TABLE_I) :]
    manifest.update(
        status="completed",
        started=0.0,
        finished=1.0,
        wall_seconds=1.0,
        physics_seconds=0.5,
        learn_episodes=EPISODES,
        updates=1 + 8 * (TEST_ROUNDS - 1),
        tests=TEST_ROUNDS,
        final_test_return=float(np.mean(final)),
        evaluation={"test_backends": test_backends, "seconds": 0.1},
    )
    files = {
        "metrics.csv": pd.DataFrame(rows, columns=COLUMNS).to_csv(index=False, float_format="%.17g").encode(),
        POLICY_FILE: policy_to_bytes(build_policy(manifest["config"])),
        "evaluation.csv": evaluation_csv(evaluation).encode(),
    }
    return {"spec": spec, "manifest": manifest, "files": files}


def build_tree(
    root: Path,
    backends: list[str],
    conditions: list[str] | None = None,
    seeds: int = 1,
    learner: str = "ppo",
    task: str = "ascent",
    grid_side: int = 2,
    steps: int = 1024,
    robot: str = "default",
    config_file: Path | None = None,
) -> Path:
    """A tree of synthetic runs: ``conditions`` (default: the task's paper grid) x ``backends`` x
    ``seeds``, each evaluated on Table I and a ``grid_side`` x ``grid_side`` held-out grid in every
    engine of ``backends``; under ``learner``'s default configuration, or ``config_file``'s."""
    config = load_config(config_file, learner=learner).with_evaluation(grid=grid_side, backends=list(backends))
    for spec in grid(backends, conditions or ["paper"], seeds, steps, learner, task, robot):
        write_result(root, synthetic_result(spec, config, list(backends)))
    return root
