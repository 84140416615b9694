"""Sim-to-sim transfer: each final policy in every engine, against its own engine.

From the runs' ``evaluation.csv`` rows (:mod:`stairbench.benchmark.evaluation`).  The unit of replication is
the run: each run is reduced to one number per test engine and staircase set (its success rate, or
its mean R(tau) of Eq. 4, over that set's staircases), and intervals are 95% percentile bootstraps over
runs (:mod:`stairbench.benchmark.stats`).  The loss in transfer pairs each run with itself: the same policy's
figure in the other engine minus its figure in its own.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from stairbench.benchmark.stats import mean_ci

SETS = {"table1": "Table I", "held-out": "held-out grid"}
FIGURES = {"success": "success rate", "progress": "mean R(tau)"}  # R(tau) of Eq. 4, on one scale for every reward


def per_run(evaluations: pd.DataFrame, figures: dict = FIGURES) -> pd.DataFrame:
    """One row per run, test engine and staircase set: its mean of each figure (success rate, mean R(tau))."""
    sel = evaluations[evaluations.metric.isin(list(figures))]
    keys = ["backend", "reward", "noise", "seed", "test_backend", "set"]
    out = sel.groupby([*keys, "metric"]).value.mean().unstack("metric").reset_index()
    out.insert(1, "condition", out.reward + "-" + out.noise)
    return out.rename(columns={"backend": "train_backend"})


def matrix(runs: pd.DataFrame, figures: dict = FIGURES) -> pd.DataFrame:
    """Per condition, train engine, test engine and set: each figure's mean over runs with its interval."""
    rows = []
    for (cond, train, test, group), g in runs.groupby(["condition", "train_backend", "test_backend", "set"]):
        row = {"condition": cond, "train": train, "test": test, "set": group, "runs": len(g)}
        for figure in figures:
            row[figure], row[f"{figure}_lo"], row[f"{figure}_hi"] = mean_ci(g[figure])
        rows.append(row)
    return pd.DataFrame(rows)


def losses(runs: pd.DataFrame, figures: dict = FIGURES) -> pd.DataFrame:
    """Per direction (train -> test engine, test != train) and set: the cross-engine figure minus the
    same policy's own-engine figure, paired by run, pooled over conditions, with its interval."""
    keys = ["train_backend", "condition", "seed", "set"]
    own = runs[runs.test_backend == runs.train_backend].set_index(keys)
    rows = []
    for (train, test, group), g in runs[runs.test_backend != runs.train_backend].groupby(
        ["train_backend", "test_backend", "set"]
    ):
        g = g.set_index(keys)
        row = {"train": train, "test": test, "set": group, "runs": len(g)}
        for figure in figures:
            diff = g[figure] - own.loc[g.index, figure]
            row[f"{figure} change"], row[f"{figure} change_lo"], row[f"{figure} change_hi"] = mean_ci(diff)
        rows.append(row)
    return pd.DataFrame(rows)


def cell(m: float, lo: float, hi: float) -> str:
    return f"{m:.2f} [{lo:.2f}, {hi:.2f}]"


def markdown(table: pd.DataFrame, figures: dict = FIGURES) -> str:
    shown = table[["condition", "train", "test", "set", "runs"]].copy()
    for figure, label in figures.items():
        shown[label] = [cell(*v) for v in zip(table[figure], table[f"{figure}_lo"], table[f"{figure}_hi"])]
    return shown.to_markdown(index=False)


def figure(table: pd.DataFrame, path: Path) -> None:
    """One heatmap per condition and staircase set: success rate, train engine x test engine."""
    conds, groups = sorted(table.condition.unique()), list(SETS)
    engines = sorted(set(table.train) | set(table.test))
    fig, axes = plt.subplots(len(groups), len(conds), figsize=(2.6 * len(conds), 2.6 * len(groups)), squeeze=False)
    for r, group in enumerate(groups):
        for c, cond in enumerate(conds):
            ax = axes[r, c]
            sub = table[(table.condition == cond) & (table.set == group)].set_index(["train", "test"])
            grid = np.full((len(engines), len(engines)), np.nan)
            for i, train in enumerate(engines):
                for j, test in enumerate(engines):
                    if (train, test) in sub.index:
                        row = sub.loc[(train, test)]
                        grid[i, j] = row.success
                        ax.text(
                            j,
                            i,
                            f"{row.success:.2f}\n[{row.success_lo:.2f}, {row.success_hi:.2f}]",
                            ha="center",
                            va="center",
                            fontsize=7,
                        )
            ax.imshow(grid, vmin=0, vmax=1, cmap="RdYlGn")
            ax.grid(False)
            ax.set_xticks(range(len(engines)), engines, fontsize=7)
            ax.set_yticks(range(len(engines)), engines, fontsize=7)
            ax.set_title(f"{cond}, {SETS[group]}", fontsize=8)
            if c == 0:
                ax.set_ylabel("trained in")
            if r == len(groups) - 1:
                ax.set_xlabel("tested in")
    fig.suptitle(
        "Sim-to-sim transfer: success rate of the final deterministic policies "
        "(mean over runs, 95% bootstrap interval over runs)",
        fontsize=9,
    )
    fig.tight_layout()
    for ext in ("png", "pdf"):
        fig.savefig(path.with_suffix(f".{ext}"), dpi=120)
    plt.close(fig)


def write_transfer(
    evaluations: pd.DataFrame, tables: Path, figures: Path | None, measures: dict = FIGURES
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The transfer matrix and losses of ``measures`` (metric -> label; the success rate first, which
    the heatmap draws)."""
    runs = per_run(evaluations, measures)
    table, lost = matrix(runs, measures), losses(runs, measures)
    table.to_csv(tables / "transfer.csv", index=False)
    (tables / "transfer.md").write_text(markdown(table, measures) + "\n")
    if figures:
        figure(table, figures / "transfer.png")
    return table, lost
