"""From tidy rows to the paper's curves: EMA smoothing, then mean and min-max over seeds.

Learning curves are indexed by learning episode, testing curves by test round (after update 1,
then every 8 updates); a testing value is the mean over the three Table I staircases, as in the
paper.  Seeds are aligned on the index and cut to the shortest seed.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable
from typing import Any

import numpy as np
import pandas as pd

EMA_LEARN, EMA_TEST = 0.95, 0.8

_SELECTIONS: dict[int, tuple[weakref.ref, int, dict]] = {}


def _forget(gone: weakref.ref) -> None:
    """A frame's selections go with it."""
    for key, entry in list(_SELECTIONS.items()):
        if entry[0] is gone:
            del _SELECTIONS[key]


def selection(df: pd.DataFrame, key: tuple, select: Callable[[], Any]) -> Any:
    """``select()``, made once per frame and ``key``: the claims and figures ask for the same
    condition's rows hundreds of times, and each boolean selection copies every column.  A frame
    is known by its identity, checked through a weak reference and its length, so a frame that is
    gone, or a new one at its address, is never served another's rows.  The frames of an analysis
    are read once and never changed, and what is selected is only read."""
    entry = _SELECTIONS.get(id(df))
    if entry is None or entry[1] != len(df) or entry[0]() is not df:
        entry = (weakref.ref(df, _forget), len(df), {})
        _SELECTIONS[id(df)] = entry
    made = entry[2]
    if key not in made:
        made[key] = select()
    return made[key]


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

    def select() -> dict[int, pd.Series]:
        rows = df[(df.phase == phase) & (df.metric == metric)]
        if phase == "test":
            rows = rows.groupby(["seed", "episode", "update"], as_index=False).value.mean()
        return {seed: g.set_index("episode").value.sort_index() for seed, g in rows.groupby("seed")}

    return dict(selection(df, ("per_seed", phase, metric), select))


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
    return selection(
        df,
        ("condition", backend, reward, noise),
        lambda: df[(df.backend == backend) & (df.reward == reward) & (df.noise == noise)],
    )
