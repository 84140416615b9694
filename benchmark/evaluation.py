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
from stairbench.core.spec import HELD_OUT_GRID, TABLE_I, StairSpec, held_out_stairs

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


def staircases(grid: int) -> list[tuple[str, str, StairSpec]]:
    """(set, name, StairSpec) for every evaluation episode: Table I first, then the held-out grid."""
    out = [("table1", name, stair) for name, stair in TABLE_I.items()]
    out += [("held-out", f"h{i}", stair) for i, stair in enumerate(held_out_stairs(grid))]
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
        test_spec = RunSpec(test_backend, c, spec.seed, spec.steps, spec.learner, spec.task)
        env = make_env(test_spec, config)
        try:
            for i, (group, name, stair) in enumerate(staircases(config["evaluation"]["grid"])):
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


def evaluated_in(manifest: dict) -> list[str]:
    """The backends a run's ``evaluation.csv`` holds, as its manifest records them."""
    if "evaluation.csv" not in manifest.get("files", {}):
        return []
    return list(manifest.get("evaluation", {}).get("test_backends", []))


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

    Files are verified first, and each run's new rows are appended and recorded in its manifest
    before the next run starts, so an interrupted ``evaluate`` resumes where it stopped.  The
    manifest's ``evaluation.added`` names the backends each later evaluation added (and, under
    ``replaced``, those whose rows it replaced), with the commit and package versions that produced
    their rows (the run's own ``git_commit`` is its training's).  A run whose policy is refused
    (:class:`stairbench.benchmark.policies.UnsafePolicy`) is listed under ``refused`` with the reason, and the
    other runs go on.
    """
    from stairbench import backends
    from stairbench.benchmark.policies import UnsafePolicy
    from stairbench.benchmark.store import read_run_file, scan_tree, write_files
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
        text = (
            without_rows_of(
                read_run_file(run_dir, "evaluation.csv", manifest["files"]["evaluation.csv"]).decode(), todo
            )
            if done
            else ""
        )
        try:
            new = to_csv(evaluate_run(run_dir, todo))
        except UnsafePolicy as err:
            summary["refused"].append(str(err))
            continue
        text = text + new.split("\n", 1)[1] if text else new
        previous = manifest.get("evaluation", {})
        # rows added after training come from the code of now, which the manifest records beside them
        record = {"test_backends": todo}
        if replace:
            record["replaced"] = [b for b in todo if b in done]
        added = [*previous.get("added", []), {**record, **state}]
        manifest["evaluation"] = {
            **previous,
            "test_backends": done + [b for b in todo if b not in done],
            "added": added,
        }
        write_files(run_dir, manifest, {"evaluation.csv": text.encode()})
        summary["evaluated"].append(run)
    return summary


def evaluated_by(manifest: dict, backend: str, state: dict) -> bool:
    """Whether the run's latest rows of ``backend`` came from the committed code ``state`` names:
    those of the last evaluation that added them, or else the training's own."""
    if backend not in evaluated_in(manifest):
        return False
    later = [a for a in manifest["evaluation"].get("added", []) if backend in a["test_backends"]]
    source = later[-1] if later else manifest
    return source["git_commit"] == state["git_commit"] and source["git_dirty"] is False


def without_rows_of(text: str, test_backends: list[str]) -> str:
    """``evaluation.csv``'s text without the rows tested in ``test_backends``; the other rows are
    kept byte for byte."""
    header, *lines = text.splitlines(keepends=True)
    column = header.rstrip("\n").split(",").index("test_backend")
    return header + "".join(line for line in lines if line.split(",")[column] not in test_backends)


def load_evaluations(root: Path, runs: dict[str, Path]) -> pd.DataFrame:
    """Every run's evaluation rows; a run without them is an error that says how to fill them in."""
    lacking = [run for run, d in runs.items() if not (d / "evaluation.csv").exists()]
    if lacking:
        raise FileNotFoundError(
            f"{len(lacking)} runs under {root} have no evaluation.csv (first: {lacking[0]}); "
            f"run `stairbench evaluate {root}` to fill them in"
        )
    return pd.concat([pd.read_csv(d / "evaluation.csv") for d in runs.values()], ignore_index=True)
