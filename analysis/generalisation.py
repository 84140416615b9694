"""The paper's generalisation claim: every final policy on the held-out grid, in its own engine.

The rows come from each run's ``evaluation.csv`` (:mod:`stairbench.benchmark.evaluation`); nothing here steps
an engine.  The grid is the centres of a 4 x 4 partition of the generator's rise and angle ranges,
so it spans them without containing any of the Table I staircases (corners and centre).
"""

from __future__ import annotations

import pandas as pd

KEYS = ["backend", "reward", "noise", "seed", "stair", "rise", "angle_deg"]


def generalisation(evaluations: pd.DataFrame, measures: tuple[str, ...] = ()) -> pd.DataFrame:
    """One row per policy and held-out staircase in the policy's own engine: success and R(tau)
    (Eq. 4), and each of a task's own ``measures`` (descent: the peak pitch rate)."""
    own = evaluations[(evaluations.backend == evaluations.test_backend) & (evaluations.set == "held-out")]
    wide = own.pivot_table(index=KEYS, columns="metric", values="value").reset_index()
    return wide[["backend", "reward", "noise", "seed", "rise", "angle_deg", "success", "progress", *measures]]


def summarise(df: pd.DataFrame, measures: dict[str, str] | None = None) -> pd.DataFrame:
    """Per engine and condition: the success rate, mean R(tau) and the mean of each of ``measures``
    (column -> label) over policies and staircases."""
    g = df.groupby(["backend", "reward", "noise"])
    out = {"success rate": g.success.mean(), "mean R(tau)": g["progress"].mean()}
    out.update({label: g[column].mean() for column, label in (measures or {}).items()})
    return pd.DataFrame({**out, "policies": g.seed.nunique(), "staircases": g.rise.count() // g.seed.nunique()}).round(
        3
    )
