"""The verdict grid: every claim and reading (rows) against every engine, configuration and number
of runs (columns), with the interval at the largest number of runs and the paper's side of it.

Built from ``claims.csv``'s rows alone, so that REPORT.md, the terminal and the file agree.
"""

from __future__ import annotations

import math
import textwrap

import pandas as pd

SYMBOLS = {"holds": "✓", "contradicted": "✗", "inconclusive": "?", "not measured": "–", "uninformative": "○"}
LEGEND = (
    "✓ holds, ✗ contradicted, ? inconclusive (with the runs per condition that would decide it, if per-run "
    "means and spreads stay as observed; > 100: over a hundred), – not measured, ○ uninformative"
)
ENGINE_ORDER = ("mujoco", "pybullet", "dart")


def shown(row) -> str:
    return row.verdict if row.evaluable else "not measured"


def columns(claims: pd.DataFrame) -> list[tuple[str, str, int]]:
    """(configuration, backend, seeds) of each column: every number of runs evaluated for the first
    (main) configuration, the largest for the others; engines in a fixed order, more runs first."""
    main = claims.configuration.iloc[0]
    levels = claims[["configuration", "backend", "seeds"]].drop_duplicates()
    # A claim no run could decide (0 runs, as a robot not yet trained in an engine) is shown as not
    # measured in its engine's column, not in a column of its own.
    counted = levels.groupby(["configuration", "backend"]).seeds.transform("max") > 0
    levels = levels[(levels.seeds > 0) | ~counted]
    keep = []
    for (config, backend), g in levels.groupby(["configuration", "backend"], sort=False):
        seeds = sorted(g.seeds, reverse=True)
        keep += [(config, backend, s) for s in (seeds if config == main else seeds[:1])]
    configs = list(dict.fromkeys(claims.configuration))

    def order(c):
        engine = ENGINE_ORDER.index(c[1]) if c[1] in ENGINE_ORDER else len(ENGINE_ORDER)
        return configs.index(c[0]), engine, c[1], -c[2]

    return sorted(keep, key=order)


def column_name(config: str, backend: str, seeds: int) -> str:
    return f"{backend} {config} n={seeds}"


def needed_text(value) -> str:
    """``runs_needed`` as written: blank, a count, or "> 100" (a count read back from CSV is a float)."""
    if value is None or (isinstance(value, float) and math.isnan(value)) or value == "":
        return ""
    return str(int(value)) if isinstance(value, float) else str(value).strip()


def cell(row) -> str:
    verdict = shown(row)
    needed = needed_text(row.runs_needed) if verdict == "inconclusive" else ""
    return f"{SYMBOLS[verdict]} {needed}".strip()


def region_text(low: float, high: float) -> str:
    """Where a claim holds, as the paper says it."""
    if any(map(math.isnan, (low, high))):
        return ""
    if math.isinf(high) and low == 0:
        return "> 0"
    if math.isinf(low) and high == 0:
        return "< 0"
    if math.isinf(high):
        return f">= {low:g}"
    if math.isinf(low):
        return f"<= {high:g}"
    return f"in [{low:g}, {high:g}]"


def label(row) -> str:
    return f"{row.text} ({row.reading})"


def largest(claims: pd.DataFrame) -> pd.DataFrame:
    """Each claim's row at the most runs of the main configuration (ties: the first engine)."""
    main = claims[(claims.configuration == claims.configuration.iloc[0]) & claims.evaluable]
    order = {c: i for i, c in enumerate(columns(claims))}
    main = main.assign(_order=[order.get((r.configuration, r.backend, r.seeds), len(order)) for r in main.itertuples()])
    return main.sort_values(["seeds", "_order"], ascending=[False, True]).groupby("claim", sort=False).head(1)


def verdict_grid(claims: pd.DataFrame) -> pd.DataFrame:
    """One row per claim and reading, in the claims' order; a column of symbols per engine,
    configuration and number of runs; the interval at the largest number of runs; the paper's side."""
    cols = columns(claims)
    top = largest(claims).set_index("claim")
    rows = []
    for key, g in claims.groupby("claim", sort=False):
        by_cell = {(r.configuration, r.backend, r.seeds): r for r in g.itertuples()}
        first = g.iloc[0]
        row = {"claim": label(first)}
        for c in cols:
            row[column_name(*c)] = cell(by_cell[c]) if c in by_cell else SYMBOLS["not measured"]
        if key in top.index:
            t = top.loc[key]
            row["interval at the most runs"] = (
                f"{t.value:.3g} [{t.ci_low:.3g}, {t.ci_high:.3g}] ({t.backend}, n={t.seeds})"
            )
        else:
            row["interval at the most runs"] = "not measured"
        row["paper: holds when"] = region_text(first.holds_from, first.holds_to)
        rows.append(row)
    return pd.DataFrame(rows)


def at_most_runs(claims: pd.DataFrame) -> pd.DataFrame:
    """Each claim's row at the most runs of every engine and configuration."""
    most = claims.groupby(["configuration", "backend"]).seeds.transform("max")
    return claims[claims.seeds == most]


def where_text(cells: pd.DataFrame) -> str:
    """The engines and configurations of some cells, each configuration once: "ppo2 (all engines)"."""
    parts = []
    for config, g in cells.groupby("configuration", sort=False):
        engines = list(g.backend)
        parts.append(f"{config} ({', '.join(engines)})")
    return ", ".join(parts)


def summary_lists(claims: pd.DataFrame) -> dict[str, list[str]]:
    """One item per claim under what holds everywhere, what is contradicted everywhere, what is
    undecided everywhere, and what depends on the engine or configuration (naming where), each
    engine and configuration at its most runs.  A long item goes on in an indented line."""
    lists: dict[str, list[str]] = {
        "holds everywhere": [],
        "is contradicted everywhere": [],
        "is undecided everywhere": [],
        "depends on the engine or configuration": [],
    }
    for _, g in at_most_runs(claims).groupby("claim", sort=False):
        measured = g[g.evaluable]
        name = label(g.iloc[0])
        verdicts = list(dict.fromkeys(measured.verdict))
        if not verdicts:
            continue
        if len(verdicts) == 1:
            kind = {
                "holds": "holds everywhere",
                "contradicted": "is contradicted everywhere",
                "inconclusive": "is undecided everywhere",
                "uninformative": "cannot inform anywhere",
            }[verdicts[0]]
            lists.setdefault(kind, [])
            lists[kind].append(f"{name}: {where_text(measured)}")
            continue
        where = [
            f"{v} in {where_text(measured[measured.verdict == v])}"
            for v in ("holds", "contradicted", "inconclusive")
            if v in verdicts
        ]
        lists["depends on the engine or configuration"].append(f"{name}:\n  " + "; ".join(where))
    return lists


def projection_check(claims: pd.DataFrame, projected_at: int = 10) -> pd.DataFrame:
    """For each engine and configuration with more than ``projected_at`` runs: each claim's verdict
    at ``projected_at`` runs, the runs its projection said would decide it, and the verdict at the
    most runs, with what came of the projection."""
    rows = []
    for (config, backend), g in claims[claims.evaluable].groupby(["configuration", "backend"], sort=False):
        most = int(g.seeds.max())
        if most <= projected_at or projected_at not in set(g.seeds):
            continue
        early, late = (g[g.seeds == n].set_index("claim") for n in (projected_at, most))
        for key in early.index.intersection(late.index):
            e, lt = early.loc[key], late.loc[key]
            rows.append(
                {
                    "engine": backend,
                    "configuration": config,
                    "claim": label(e),
                    f"n={projected_at}": e.verdict,
                    "projected": projection_text(e),
                    f"n={most}": lt.verdict,
                    "outcome": outcome(e, lt, most),
                }
            )
    return pd.DataFrame(rows)


def projection_text(early) -> str:
    if early.verdict != "inconclusive":
        return ""
    needed = needed_text(early.runs_needed)
    return (
        f"{early.would_be} at n={needed}"
        if isinstance(early.would_be, str) and early.would_be
        else f"undecided at n {needed}"
    )


def outcome(early, late, most: int) -> str:
    if early.verdict != "inconclusive":
        return "kept" if late.verdict == early.verdict else f"was {early.verdict}, now {late.verdict}"
    text = needed_text(early.runs_needed)
    needed = None if text.startswith(">") or not text else int(text)
    if needed is not None and needed <= most:
        if late.verdict == early.would_be:
            return "decided as projected"
        return "not decided yet" if late.verdict == "inconclusive" else f"decided the other way ({late.verdict})"
    return (
        "undecided, as projected"
        if late.verdict == "inconclusive"
        else f"decided sooner than projected ({late.verdict})"
    )


def learner_verdicts(claims: pd.DataFrame, keys: tuple[str, ...]) -> pd.DataFrame:
    """For each claim of ``keys`` (rows: its label and key) and learner (columns): its verdict over
    every engine and configuration of the learner at their most runs, as one word where they agree,
    else the count of each symbol."""
    cells = at_most_runs(claims)
    cells = cells[cells.claim.isin(keys) & cells.evaluable]
    learners = list(dict.fromkeys(claims.learner))
    rows = []
    for key, g in cells.groupby("claim", sort=False):
        row = {"claim": label(g.iloc[0]), "key": key}
        for learner in learners:
            verdicts = list(g[g.learner == learner].verdict)
            if not verdicts:
                row[learner] = SYMBOLS["not measured"]
            elif len(set(verdicts)) == 1:
                row[learner] = f"{verdicts[0]} ({len(verdicts)})"
            else:
                row[learner] = " ".join(
                    f"{SYMBOLS[v]}{verdicts.count(v)}"
                    for v in ("holds", "contradicted", "inconclusive")
                    if v in verdicts
                )
        rows.append(row)
    return pd.DataFrame(rows)


def under_every_learner(table: pd.DataFrame) -> list[str]:
    """REPORT.md's lines from :func:`learner_verdicts`: the claims (by key) that hold, and those that
    are contradicted, under every learner in every engine and configuration measured."""
    learners = [c for c in table.columns if c not in ("claim", "key")]
    agree = {
        v: [r["key"] for r in table.to_dict(orient="records") if all(str(r[x]).startswith(v) for x in learners)]
        for v in ("holds", "contradicted")
    }
    n = len(agree["contradicted"])
    return [
        f"**Across learners** ({', '.join(learners)}; each engine and configuration at its most runs), of the paper's "
        f"{len(table)} reward claims and readings:",
        f"under every learner, {len(agree['holds'])} hold ({', '.join(agree['holds']) or 'none'}) and {n} "
        f"{'is' if n == 1 else 'are'} contradicted ({', '.join(agree['contradicted']) or 'none'}); the rest differ "
        "by learner or engine, or are undecided.",
        "",
    ]


DEPENDS = "depends on the engine"


def section_of(claims: pd.DataFrame) -> dict[str, list[str]]:
    """Claim keys by what they show at each engine's most runs, for the short summary; a claim whose
    verdict depends on the engine says which engines give which."""
    most = claims[claims.seeds == claims.groupby("backend").seeds.transform("max")]
    out: dict[str, list[str]] = {}
    for key, g in most.groupby("claim", sort=False):
        measured = g[g.evaluable]
        verdicts = sorted(set(measured.verdict))
        if len(verdicts) > 1:
            where = "; ".join(f"{v} in {', '.join(sorted(measured[measured.verdict == v].backend))}" for v in verdicts)
            out.setdefault(DEPENDS, []).append(f"{key}: {where}")
        else:
            out.setdefault(verdicts[0] if verdicts else "not measured", []).append(key)
    return out


def listed(kind: str, keys: list[str]) -> str:
    """A summary item, ``- kind (n): key, key, ...``, wrapped at 190 characters between keys."""
    return textwrap.fill(
        f"- {kind} ({len(keys)}): {', '.join(keys) or 'none'}", 190, subsequent_indent="  ", break_on_hyphens=False
    )


def summary_lines(claims: pd.DataFrame) -> list[str]:
    """The short summary: one item per verdict, its claim keys wrapped whole; each claim that
    depends on the engine on a line of its own, saying where it gives what."""
    lines = []
    for kind, keys in section_of(claims).items():
        if kind == DEPENDS:
            lines += [f"- {kind} ({len(keys)}):"] + [f"  - {key}" for key in keys]
        else:
            lines.append(listed(kind, keys))
    return lines
