"""A final policy, evaluated once, in every engine: the rows behind generalisation and transfer.

Each trained policy runs deterministically on the three Table I staircases and on the held-out
grid (:func:`stairbench.core.spec.held_out_stairs`) in every registered backend, its own included.  The
runner does it inside the worker right after training, so the cost runs in parallel with the other
runs and ``stairbench analyze`` only reads; ``stairbench evaluate RUNS`` fills in what is missing
(runs made before this stage, or a backend registered after them) without retraining anything, and
``--replace`` evaluates again in a backend whose model changed.

Rows are tidy, one per episode and metric, and carry the engine the policy was trained in
(``backend``) and the one it is tested in (``test_backend``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from stairbench.benchmark.conditions import RunSpec
from stairbench.core.spec import DEFAULT_ROBOT, HELD_OUT_GRID, RobotSpec, StairSpec, held_out_stairs, table_one

COLUMNS = ["backend", "reward", "noise", "seed", "test_backend", "set", "stair", "rise", "angle_deg", "metric", "value"]
METRICS = (
    "return",
    "success",
    "length",
    "progress",
    "instability",
    "instability_chassis",
    "projection",
    "projection_incline",
)


def staircases(grid: int, robot: RobotSpec = DEFAULT_ROBOT) -> list[tuple[str, str, StairSpec]]:
    """(set, name, StairSpec) for every evaluation episode: ``robot``'s Table I first, then its
    held-out grid (both relative to its H_critical)."""
    out = [("table1", name, stair) for name, stair in table_one(robot).items()]
    out += [("held-out", f"h{i}", stair) for i, stair in enumerate(held_out_stairs(grid, robot))]
    return out


def evaluate_policy(model, spec: RunSpec, config: dict, test_backends: list[str]) -> list[tuple]:
    """Rows of the deterministic ``model`` on every evaluation staircase in each test backend; the
    held-out grid's size is the config's ``evaluation.grid``."""
    from stairbench.benchmark.learners.protocol import make_env, run_test_episode
    from stairbench.benchmark.tasks import get_task

    c = spec.condition
    metrics = METRICS + get_task(spec.task).metrics
    rows = []
    for test_backend in test_backends:
        test_spec = RunSpec(test_backend, c, spec.seed, spec.steps, spec.learner, spec.task, spec.robot)
        env = make_env(test_spec, config)
        try:
            for i, (group, name, stair) in enumerate(staircases(config["evaluation"]["grid"], env.robot)):
                stats = run_test_episode(model, env, seed=i, stair=stair)
                rows += [
                    (
                        spec.backend,
                        c.reward,
                        c.noise,
                        spec.seed,
                        test_backend,
                        group,
                        name,
                        stair.rise,
                        float(np.degrees(stair.angle)),
                        m,
                        float(stats[m]),
                    )
                    for m in metrics
                ]
        finally:
            env.close()
    return rows


def to_csv(rows: list[tuple]) -> str:
    return pd.DataFrame(rows, columns=COLUMNS).to_csv(index=False, float_format="%.17g")


def evaluate_run(run_dir: Path, test_backends: list[str]) -> list[tuple]:
    """Rows of a stored policy in ``test_backends``, with the config it was trained with."""
    from stairbench.benchmark.store import load_policy, load_run
    from stairbench.benchmark.training import configure_torch

    configure_torch()
    spec, cfg = load_run(run_dir)
    cfg = {**cfg, "evaluation": cfg.get("evaluation", {"grid": HELD_OUT_GRID})}
    return evaluate_policy(load_policy(run_dir), spec, cfg, test_backends)


def fill_in(
    root: Path, test_backends: list[str] | None = None, progress: bool = True, replace: bool = False
) -> dict[str, list[str]]:
    """Evaluate every completed run under ``root`` in each of ``test_backends`` (default: every
    registered backend) that its ``evaluation.csv`` lacks; returns run paths by what was done.

    With ``replace``, the rows of ``test_backends`` are evaluated again and replace those the file
    holds: for a backend whose model changed after the runs were made.  A run whose rows of a
    backend came from the committed code of now already counts as replaced, so an interrupted
    replacement resumes too.

    Files are verified first, and each run's new rows are stored with its manifest before the next
    run starts (:func:`stairbench.benchmark.store.add_evaluation`), so an interrupted ``evaluate``
    resumes where it stopped.  A run whose policy is refused
    (:class:`stairbench.benchmark.policies.UnsafePolicy`) is listed under ``refused`` with the reason, and the
    other runs go on.
    """
    from stairbench import backends
    from stairbench.benchmark.policies import UnsafePolicy
    from stairbench.benchmark.store import add_evaluation, evaluated_by, evaluated_in, scan_tree
    from stairbench.core.provenance import git_state, platform_record, versions

    if replace and not test_backends:
        raise ValueError("replacing evaluations needs the backends whose rows to replace, e.g. --backend dart")
    wanted = list(test_backends or sorted(backends.BACKENDS))
    unknown = [b for b in wanted if b not in backends.BACKENDS]
    if unknown:
        raise ValueError(f"unknown backend(s) {unknown}; valid backends: {sorted(backends.BACKENDS)}")
    tree = scan_tree(root)
    tree.check()
    if not tree.runs:
        raise FileNotFoundError(f"no completed runs under {root}")
    state = {**git_state(), "versions": versions(), "platform": platform_record()}  # once: the same for every run
    summary: dict[str, list[str]] = {"evaluated": [], "up to date": [], "refused": []}
    for run, run_dir in tqdm(tree.runs.items(), desc="evaluate", unit="run", disable=not progress):
        manifest = tree.manifests[run]
        done = evaluated_in(manifest)
        if replace:
            todo = [b for b in wanted if not evaluated_by(manifest, b, state)]
        else:
            todo = [b for b in wanted if b not in done]
        if not todo:
            summary["up to date"].append(run)
            continue
        try:
            rows = to_csv(evaluate_run(run_dir, todo))
        except UnsafePolicy as err:
            summary["refused"].append(str(err))
            continue
        add_evaluation(run_dir, manifest, rows, todo, replace, state)
        summary["evaluated"].append(run)
    return summary
