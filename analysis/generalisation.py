"""The paper's generalisation claim: every final policy on a held-out grid of staircases.

The grid is the centres of a 4 x 4 (``grid`` x ``grid``) partition of the generator's rise and angle ranges, so it spans
them without containing any of the Table I staircases (corners and centre).
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from benchmark.runner import completed_runs
from benchmark.spec import BETA_RANGE, DEFAULT_ROBOT, StairSpec

GRID = 4


def held_out_stairs(grid: int = GRID) -> list[StairSpec]:
    lo, hi = DEFAULT_ROBOT.rise_range
    fractions = (np.arange(grid) + 0.5) / grid
    return [StairSpec(rise=float(lo + f * (hi - lo)), angle=float(BETA_RANGE[0] + g * (BETA_RANGE[1] - BETA_RANGE[0])))
            for f in fractions for g in fractions]


def evaluate_policy(run_dir: str, grid: int = GRID) -> list[dict]:
    import torch

    from benchmark.runner import load_policy, load_run
    from benchmark.training import make_env, run_test_episode

    torch.set_num_threads(1)
    spec, cfg = load_run(run_dir)
    model = load_policy(run_dir)
    rows = []
    for i, stair in enumerate(held_out_stairs(grid)):
        env = make_env(spec, cfg, stair)
        stats = run_test_episode(model, env, seed=i)
        env.close()
        rows.append({"backend": spec.backend, "reward": spec.condition.reward, "noise": spec.condition.noise,
                     "seed": spec.seed, "rise": stair.rise, "angle_deg": float(np.degrees(stair.angle)),
                     "success": float(stats["success"]), "return": stats["return"]})
    return rows


def runs_with_policies(root: Path) -> list[str]:
    return [str(d) for d in completed_runs(root).values() if (d / "policy.zip").exists()]


def evaluate_all(root: Path, workers: int = 2, grid: int = GRID) -> pd.DataFrame:
    runs = runs_with_policies(root)
    rows: list[dict] = []
    with ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:
        results = pool.map(evaluate_policy, runs, [grid] * len(runs))
        for result in tqdm(results, total=len(runs), desc="generalisation", unit="policy"):
            rows.extend(result)
    return pd.DataFrame(rows)


def summarise(df: pd.DataFrame) -> pd.DataFrame:
    g = df.groupby(["backend", "reward", "noise"])
    return pd.DataFrame({"success rate": g.success.mean(), "mean return": g["return"].mean(),
                         "policies": g.seed.nunique(), "staircases": g.rise.count() // g.seed.nunique()}).round(3)
