"""Aggregates as rliable reports them: IQM and mean of the final test return, and the probability
of improvement between rewards, per engine, with the run as the unit.

Each run contributes one number, its final test return R(tau) of Eq. 4 (the distance return, on
the same 0-1 scale for every reward; the mean over the Table I staircases of its last test round);
intervals are 95% percentile bootstraps over runs (:mod:`stairbench.benchmark.stats`).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd

from stairbench.analysis.claims import RETURN, final_test
from stairbench.benchmark.conditions import PAPER_CONDITIONS, Condition
from stairbench.benchmark.stats import iqm_ci, mean_ci, probability_of_improvement

REWARDS = ("default", "nesm", "sp")


def conditions_of(df: pd.DataFrame) -> list[Condition]:
    """The paper's six conditions, then any other condition the rows hold (a plugin's)."""
    present = {Condition(r, n) for r, n in df[["reward", "noise"]].drop_duplicates().itertuples(index=False)}
    return [c for c in PAPER_CONDITIONS if c in present] + sorted(present - set(PAPER_CONDITIONS))


def aggregates(df: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for backend in sorted(df.backend.unique()):
        sub = df[df.backend == backend]
        for cond in conditions_of(sub):
            try:
                values = final_test(sub, cond.reward, cond.noise, RETURN)
            except ValueError:  # a condition without test rows in this engine
                continue
            row = {"backend": backend, "condition": cond.name, "runs": len(values)}
            row["IQM"], row["IQM_lo"], row["IQM_hi"] = iqm_ci(values)
            row["mean"], row["mean_lo"], row["mean_hi"] = mean_ci(values)
            rows.append(row)
    return pd.DataFrame(rows)


def improvements(df: pd.DataFrame) -> pd.DataFrame:
    """P(a run of condition X ends with a higher final test R(tau) than a run of Y): the paper's
    rewards against each other without noise, and every other condition against ``default`` at its
    noise level."""
    rows = []
    for backend in sorted(df.backend.unique()):
        sub = df[df.backend == backend]
        pairs = [(Condition(x), Condition(y)) for x in REWARDS for y in REWARDS if x != y]
        pairs += [(c, Condition("default", c.noise)) for c in conditions_of(sub) if c not in PAPER_CONDITIONS]
        for x, y in pairs:
            try:
                a, b = final_test(sub, x.reward, x.noise, RETURN), final_test(sub, y.reward, y.noise, RETURN)
            except ValueError:  # a condition without test rows in this engine
                continue
            p, lo, hi = probability_of_improvement(a, b)
            rows.append(
                {
                    "backend": backend,
                    "X": x.name,
                    "Y": y.name,
                    "runs": f"{len(a)} vs {len(b)}",
                    "P(X > Y)": p,
                    "lo": lo,
                    "hi": hi,
                }
            )
    return pd.DataFrame(rows)


def interval_figure(table: pd.DataFrame, path: Path) -> None:
    """rliable's interval plot: per engine, IQM and mean of each condition with their intervals."""
    backends = sorted(table.backend.unique())
    per_engine = int(table.groupby("backend").size().max())
    fig, axes = plt.subplots(len(backends), 2, figsize=(9, 0.45 * per_engine * len(backends) + 1.2), squeeze=False)
    for r, backend in enumerate(backends):
        sub = table[table.backend == backend].reset_index(drop=True)
        for c, stat in enumerate(("IQM", "mean")):
            ax = axes[r, c]
            for i, row in sub.iterrows():
                ax.barh(
                    i,
                    row[f"{stat}_hi"] - row[f"{stat}_lo"],
                    left=row[f"{stat}_lo"],
                    height=0.6,
                    color=f"C{i}",
                    alpha=0.5,
                )
                ax.plot([row[stat]] * 2, [i - 0.3, i + 0.3], color="k", lw=1.5)
            ax.set_yticks(range(len(sub)), [f"{n} ({k})" for n, k in zip(sub.condition, sub.runs)], fontsize=8)
            ax.set_xlim(-0.02, 1.02)
            ax.set_title(f"{backend}: {stat} of final test R(tau)", fontsize=9)
            ax.invert_yaxis()
    fig.suptitle(
        "Final test R(tau) of Eq. 4 per run (Table I mean): point and 95% bootstrap interval over runs", fontsize=9
    )
    fig.tight_layout()
    for ext in ("png", "pdf"):
        fig.savefig(path.with_suffix(f".{ext}"), dpi=120)
    plt.close(fig)


def write_aggregates(df: pd.DataFrame, tables: Path, figures: Path | None) -> tuple[pd.DataFrame, pd.DataFrame]:
    table, poi = aggregates(df), improvements(df)
    table.to_csv(tables / "aggregates.csv", index=False)
    poi.to_csv(tables / "improvement.csv", index=False)
    (tables / "aggregates.md").write_text(
        table.to_markdown(index=False, floatfmt=".3f") + "\n\n" + poi.to_markdown(index=False, floatfmt=".3f") + "\n"
    )
    if figures:
        interval_figure(table, figures / "aggregates.png")
    return table, poi
