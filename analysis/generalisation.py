"""The paper's generalisation claim: every final policy on a held-out grid of staircases.

The grid is the centres of a 4 x 4 (``grid`` x ``grid``) partition of the generator's rise and angle ranges, so it spans
them without containing any of the Table I staircases (corners and centre).
"""

from __future__ import annotations

import json
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from benchmark.spec import BETA_RANGE, DEFAULT_ROBOT, StairSpec

GRID = 4


def held_out_stairs(grid: int = GRID) -> list[StairSpec]:
    lo, hi = DEFAULT_ROBOT.rise_range
    fractions = (np.arange(grid) + 0.5) / grid
    return [StairSpec(rise=float(lo + f * (hi - lo)), angle=float(BETA_RANGE[0] + g * (BETA_RANGE[1] - BETA_RANGE[0])))
            for f in fractions for g in fractions]


def evaluate_policy(run_dir: str, grid: int = GRID) -> list[dict]:
    import torch

    from benchmark.env import StairClimbEnv
    from benchmark.runner import load_policy
    from benchmark.training import run_test_episode

    torch.set_num_threads(1)
    manifest = json.loads((Path(run_dir) / "manifest.json").read_text())
    cfg = manifest["config"]
    model = load_policy(run_dir)
    rows = []
    for i, stair in enumerate(held_out_stairs(grid)):
        env = StairClimbEnv(backend=cfg["backend"], reward=cfg["reward"], noise=cfg["noise"], stair=stair,
                            **cfg["env"])
        stats = run_test_episode(model, env, seed=i)
        env.close()
        rows.append({"backend": cfg["backend"], "reward": cfg["reward"], "noise": cfg["noise"], "seed": cfg["seed"],
                     "rise": stair.rise, "angle_deg": float(np.degrees(stair.angle)),
                     "success": float(stats["success"]), "return": stats["return"]})
    return rows


def completed_runs(root: Path) -> list[str]:
    out = []
    for m in sorted(root.rglob("manifest.json")):
        if json.loads(m.read_text()).get("status") == "completed" and (m.parent / "policy.zip").exists():
            out.append(str(m.parent))
    return out


def evaluate_all(root: Path, workers: int = 2, grid: int = GRID) -> pd.DataFrame:
    runs = completed_runs(root)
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
