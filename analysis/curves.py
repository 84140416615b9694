"""From tidy rows to the paper's curves: EMA smoothing, then mean and min-max over seeds.

Learning curves are indexed by learning episode, testing curves by test round (after update 1,
then every 8 updates); a testing value is the mean over the three Table I staircases, as in the
paper.  Seeds are aligned on the index and cut to the shortest seed.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

EMA_LEARN, EMA_TEST = 0.95, 0.8


def ema(values: np.ndarray, coefficient: float) -> np.ndarray:
    """s_t = c * s_{t-1} + (1 - c) * x_t, started at the first value (TensorBoard's smoothing)."""
    out = np.empty(len(values))
    acc = values[0] if len(values) else 0.0
    for i, v in enumerate(values):
        acc = coefficient * acc + (1 - coefficient) * v
        out[i] = acc
    return out


def per_seed(df: pd.DataFrame, phase: str, metric: str) -> dict[int, pd.Series]:
    """Raw per-seed series (index: episode or test round) for one condition's rows."""
    rows = df[(df.phase == phase) & (df.metric == metric)]
    if phase == "test":
        rows = rows.groupby(["seed", "episode", "update"], as_index=False).value.mean()
    return {seed: g.set_index("episode").value.sort_index() for seed, g in rows.groupby("seed")}


def band(df: pd.DataFrame, phase: str, metric: str) -> pd.DataFrame:
    """Smoothed curve: columns x, mean, min, max (over seeds) and, for tests, the update number."""
    series = per_seed(df, phase, metric)
    if not series:
        return pd.DataFrame(columns=["x", "mean", "min", "max"])
    n = min(len(s) for s in series.values())
    c = EMA_LEARN if phase == "learn" else EMA_TEST
    stack = np.stack([ema(s.values[:n], c) for s in series.values()])
    out = pd.DataFrame({"x": np.arange(n), "mean": stack.mean(0), "min": stack.min(0), "max": stack.max(0)})
    if phase == "test":
        first = df[(df.phase == "test") & (df.metric == metric)]
        out["x"] = first.groupby("episode")["update"].first().sort_index().values[:n]
    return out


def condition_rows(df: pd.DataFrame, backend: str, reward: str, noise: str) -> pd.DataFrame:
    return df[(df.backend == backend) & (df.reward == reward) & (df.noise == noise)]
