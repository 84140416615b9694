"""Tables I-III, as Markdown and CSV.

Table II pools every learning episode and Table III every test episode (all rounds, the three
Table I staircases) of the default reward's three seeds, per noise level: mean +- std, as the
paper's tables give them.
"""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from benchmark.spec import DEFAULT_ROBOT, TABLE_I

NOISE_ORDER = ["none", "low", "medium", "high"]
NOISE_TITLE = {"none": "Without", "low": "Low", "medium": "Medium", "high": "High"}
PAPER_TABLE_II = {"I": ["0.017 ± 0.021", "0.015 ± 0.017", "0.013 ± 0.025", "0.005 ± 0.009"],
                  "P/P_max": ["0.962 ± 0.047", "0.986 ± 0.007", "0.966 ± 0.029", "0.967 ± 0.026"]}
PAPER_TABLE_III = {"I": ["0.018 ± 0.01", "0.022 ± 0.008", "0.017 ± 0.01", "0.015 ± 0.01"],
                   "P/P_max": ["0.991 ± 0.003", "0.99 ± 0.003", "0.992 ± 0.002", "0.99 ± 0.003"]}


def table_one() -> pd.DataFrame:
    lo, hi = DEFAULT_ROBOT.rise_range
    rows = []
    for name, s in TABLE_I.items():
        rows.append({"type": name, "step height": {"small": "H_rise^min", "medium": "0.5 (H^min + H^max)",
                                                   "big": "H_rise^max"}[name],
                     "rise [m]": round(s.rise, 4), "angle [deg]": round(math.degrees(s.angle), 2),
                     "tread [m]": round(s.tread, 4)})
    return pd.DataFrame(rows)


def noise_table(df: pd.DataFrame, backend: str, phase: str) -> pd.DataFrame:
    """I and P/P_max, mean +- std, for each noise level of the default reward in one engine."""
    sel = df[(df.backend == backend) & (df.reward == "default") & (df.phase == phase)]
    out = {}
    for noise in NOISE_ORDER:
        rows = sel[sel.noise == noise]
        cells = {}
        for metric, label in (("instability", "I"), ("projection", "P/P_max")):
            v = rows[rows.metric == metric].value
            cells[label] = f"{v.mean():.3f} ± {v.std():.3f}" if len(v) else "n/a"
        out[NOISE_TITLE[noise]] = cells
    return pd.DataFrame(out).rename_axis("measure")


def paper_table(values: dict) -> pd.DataFrame:
    return pd.DataFrame(values, index=[NOISE_TITLE[n] for n in NOISE_ORDER]).T.rename_axis("measure")


def write_tables(df: pd.DataFrame, out_dir: Path) -> dict[str, pd.DataFrame]:
    out_dir.mkdir(parents=True, exist_ok=True)
    tables = {"table1_staircases": table_one()}
    for backend in sorted(df.backend.unique()):
        tables[f"table2_learning_{backend}"] = noise_table(df, backend, "learn")
        tables[f"table3_testing_{backend}"] = noise_table(df, backend, "test")
    for name, table in tables.items():
        table.to_csv(out_dir / f"{name}.csv", index=name != "table1_staircases")
        (out_dir / f"{name}.md").write_text(table.to_markdown(index=name != "table1_staircases") + "\n")
    return tables
