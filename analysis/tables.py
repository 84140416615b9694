"""Tables I-III, as Markdown and CSV.

The paper gives Tables II (learning) and III (testing) as mean +- std of I and P/P_max for the
default reward at each noise level, without saying which episodes they average or over which steps
P is taken.  So each table is given under declared readings, side by side:

* ``every episode``: mean +- std over every episode of every run (for Table III every test round
  from update 1 on, the three Table I staircases);
* ``converged``: one value per run, its last 20 learning episodes (Table II) or its last test round
  (Table III), then mean +- std over runs;

and for each, I at the centroid G and at the chassis origin, P/P_max over every step and over the
steps while G is over the incline (I's window).  ``closeness`` ranks the readings by how near their
means lie to the paper's; it says which is nearest, not which is right.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from stairbench.core.spec import DEFAULT_ROBOT, RobotSpec
from stairbench.core.spec import table_one as staircases_of

NOISE_ORDER = ["none", "low", "medium", "high"]
NOISE_TITLE = {"none": "Without", "low": "Low", "medium": "Medium", "high": "High"}
PAPER_TABLE_II = {
    "I": ["0.017 ± 0.021", "0.015 ± 0.017", "0.013 ± 0.025", "0.005 ± 0.009"],
    "P/P_max": ["0.962 ± 0.047", "0.986 ± 0.007", "0.966 ± 0.029", "0.967 ± 0.026"],
}
PAPER_TABLE_III = {
    "I": ["0.018 ± 0.01", "0.022 ± 0.008", "0.017 ± 0.01", "0.015 ± 0.01"],
    "P/P_max": ["0.991 ± 0.003", "0.99 ± 0.003", "0.992 ± 0.002", "0.99 ± 0.003"],
}


def table_one(robot: RobotSpec = DEFAULT_ROBOT) -> pd.DataFrame:
    """Table I as the paper defines it, relative to ``robot``'s H_critical: each robot has its own."""
    rows = []
    for name, s in staircases_of(robot).items():
        rows.append(
            {
                "type": name,
                "step height": {"small": "H_rise^min", "medium": "0.5 (H^min + H^max)", "big": "H_rise^max"}[name],
                "rise [m]": round(s.rise, 4),
                "angle [deg]": round(math.degrees(s.angle), 2),
                "tread [m]": round(s.tread, 4),
            }
        )
    return pd.DataFrame(rows)


MEASURES = {
    "instability": "I, centroid G [m]",
    "instability_chassis": "I, chassis origin [m]",
    "projection": "P/P_max, every step",
    "projection_incline": "P/P_max, G over the incline",
}
READINGS = ("every episode", "converged")
WINDOW = 20
PAPER_MEASURE = {
    "instability": "I",
    "instability_chassis": "I",
    "projection": "P/P_max",
    "projection_incline": "P/P_max",
}


def reading_values(rows: pd.DataFrame, phase: str, reading: str) -> np.ndarray:
    """The values one table cell averages: every episode's, or one per run (see the module docstring)."""
    if reading == "every episode":
        return rows.value.dropna().values
    per_run = []
    for _, g in rows.groupby("seed"):
        if phase == "learn":
            per_run.append(g.sort_values("episode").value.values[-WINDOW:])
        else:
            per_run.append(g[g.episode == g.episode.max()].value.values)
    return np.array([np.nanmean(v) for v in per_run if np.isfinite(v).any()])


def noise_cells(df: pd.DataFrame, backend: str, phase: str) -> pd.DataFrame:
    """Tidy cells: reading, measure, noise, mean, std and n (episodes or runs) for the default reward."""
    sel = df[(df.backend == backend) & (df.reward == "default") & (df.phase == phase)]
    out = []
    for reading in READINGS:
        for metric in MEASURES:
            for noise in NOISE_ORDER:
                v = reading_values(sel[(sel.noise == noise) & (sel.metric == metric)], phase, reading)
                out.append(
                    {
                        "reading": reading,
                        "metric": metric,
                        "noise": noise,
                        "n": len(v),
                        "mean": v.mean() if len(v) else math.nan,
                        "std": v.std(ddof=1) if len(v) > 1 else math.nan,
                    }
                )
    return pd.DataFrame(out)


def noise_table(cells: pd.DataFrame) -> pd.DataFrame:
    """mean +- std (n) per reading and measure (rows) and noise level (columns)."""

    def text(r):
        return "n/a" if not r.n else f"{r['mean']:.3f} ± {r['std']:.3f} (n={r.n})"

    shown = cells.assign(
        cell=cells.apply(text, axis=1), measure=cells.metric.map(MEASURES), level=cells.noise.map(NOISE_TITLE)
    )
    table = shown.pivot(index=["reading", "measure"], columns="level", values="cell")
    order = [(r, MEASURES[m]) for r in READINGS for m in MEASURES]
    return table.loc[order, [NOISE_TITLE[n] for n in NOISE_ORDER]].reset_index()


def paper_means(values: dict) -> dict[str, np.ndarray]:
    """The paper's table as numbers: measure -> (mean, std) per noise level, shape (4, 2)."""
    return {k: np.array([[float(x) for x in cell.split(" ± ")] for cell in cells]) for k, cells in values.items()}


def mean_of_finite(values: np.ndarray) -> float:
    """The mean of the finite values; nan when there are none (one run has no spread)."""
    finite = values[np.isfinite(values)]
    return float(finite.mean()) if len(finite) else math.nan


def closeness(cells: pd.DataFrame, paper: dict) -> pd.DataFrame:
    """For each reading and measure, the mean over the noise levels of |ours - paper| for the means
    and for the spreads, nearest first within each of the paper's two measures."""
    numbers = paper_means(paper)
    out = []
    for (reading, metric), g in cells.groupby(["reading", "metric"], sort=False):
        ours = g.set_index("noise").loc[NOISE_ORDER]
        ref = numbers[PAPER_MEASURE[metric]]
        if ours["mean"].isna().all():
            continue
        out.append(
            {
                "paper measure": PAPER_MEASURE[metric],
                "reading": reading,
                "measure": MEASURES[metric],
                "mean |ours - paper|, means": mean_of_finite(np.abs(ours["mean"].values - ref[:, 0])),
                "mean |ours - paper|, spreads": mean_of_finite(np.abs(ours["std"].values - ref[:, 1])),
            }
        )
    table = pd.DataFrame(out)
    return table.sort_values(["paper measure", "mean |ours - paper|, means"]).reset_index(drop=True) if out else table


def paper_table(values: dict) -> pd.DataFrame:
    return pd.DataFrame(values, index=[NOISE_TITLE[n] for n in NOISE_ORDER]).T.rename_axis("measure")


def write_tables(
    df: pd.DataFrame, out_dir: Path, beside_paper: bool = True, robot: RobotSpec = DEFAULT_ROBOT
) -> dict[str, pd.DataFrame]:
    """Tables I-III (I for the runs' ``robot``; II and III per engine, under every reading) and,
    ``beside_paper``, their closeness to the paper's (which measured ascent only)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    tables = {"table1_staircases": table_one(robot)}
    for backend in sorted(df.backend.unique()):
        for phase, name, paper in (
            ("learn", "table2_learning", PAPER_TABLE_II),
            ("test", "table3_testing", PAPER_TABLE_III),
        ):
            cells = noise_cells(df, backend, phase)
            tables[f"{name}_{backend}"] = noise_table(cells)
            if beside_paper:
                tables[f"{name}_{backend}_closeness"] = closeness(cells, paper)
    for name, table in tables.items():
        table.to_csv(out_dir / f"{name}.csv", index=False)
        (out_dir / f"{name}.md").write_text(table.to_markdown(index=False, floatfmt=".4f") + "\n")
    return tables
