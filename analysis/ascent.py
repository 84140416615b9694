"""Ascent, the paper's task: its part of ``stairbench analyze`` (:mod:`stairbench.analysis.pipeline`)
and the main REPORT.md, one function per section over a :class:`Report`.

Beyond every task's steps, ascent sets Tables II and III beside the paper's, decides the claims
under the paper's own protocol (3 seeds) too, folds the aggregates, compares the learners and
checks the projections of runs needed.
"""

from __future__ import annotations

import platform
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from stairbench.analysis.aggregates import write_aggregates
from stairbench.analysis.claims import (
    CONVERGENCE_BAND,
    PAPER_CONVERGENCE,
    PAPER_STEPS_PER_EPISODE,
    REWARD_CLAIMS,
    REWARDS,
    convergence,
)
from stairbench.analysis.figures import FigureWorker, claims_figure, configuration_overlay, write_figures
from stairbench.analysis.generalisation import summarise
from stairbench.analysis.learners import compare_learners
from stairbench.analysis.pipeline import (
    PAPER_SEEDS,
    Analysed,
    TaskAnalysis,
    TaskReport,
    claims_at_every_level,
    configuration_of,
    details,
    learner_of,
    md,
    task_of,
    transfer_default,
    transfer_lines,
    was_drawn,
)
from stairbench.analysis.tables import PAPER_TABLE_II, PAPER_TABLE_III, paper_table
from stairbench.analysis.verdicts import (
    ENGINE_ORDER,
    LEGEND,
    SYMBOLS,
    learner_verdicts,
    projection_check,
    summary_lists,
    under_every_learner,
)
from stairbench.benchmark.conditions import PAPER_CONDITIONS
from stairbench.benchmark.stats import mean_ci, stratified_mean_ci
from stairbench.benchmark.store import load_evaluations
from stairbench.benchmark.tasks import DEFAULT_TASK


def convergence_table(frames: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Per engine and configuration: convergence in episodes and in time steps, pooled over the
    three rewards (strata) and per reward, mean [95% interval] over runs, beside the paper's."""
    rows = []
    for name, df in frames.items():
        for backend in sorted(df.backend.unique()):
            sub = df[df.backend == backend]
            try:
                strata = {unit: [convergence(sub, r, "none", unit) for r in REWARDS] for unit in ("episodes", "steps")}
            except ValueError:
                continue
            row = {"backend": backend, "configuration": name, "runs per reward": len(strata["episodes"][0])}
            for unit, fmt in (("episodes", "{:.0f}"), ("steps", "{:.0f}")):
                m, lo, hi = stratified_mean_ci(strata[unit])
                row[f"{unit}, pooled"] = f"{fmt.format(m)} [{fmt.format(lo)}, {fmt.format(hi)}]"
                for r, v in zip(REWARDS, strata[unit]):
                    m, lo, hi = mean_ci(v)
                    row[f"{unit}, {r}"] = f"{fmt.format(m)} [{fmt.format(lo)}, {fmt.format(hi)}]"
            rows.append(row)
    return pd.DataFrame(rows)


def pooled_convergence(frames: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """The pooled columns of :func:`convergence_table` (none where no engine has all three rewards)."""
    table = convergence_table(frames)
    return (
        table[["backend", "configuration", "runs per reward", "episodes, pooled", "steps, pooled"]]
        if len(table)
        else table
    )


def episode_counts(frames: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Per engine and configuration: learning episodes per run and steps per learning episode."""
    rows = []
    for name, df in frames.items():
        learn = df[(df.phase == "learn") & (df.metric == "length")]
        for backend, g in learn.groupby("backend"):
            per_run = g.groupby(["reward", "noise", "seed"])
            episodes, length = per_run.episode.nunique().values, per_run.value.mean().values
            e, elo, ehi = mean_ci(episodes)
            s, slo, shi = mean_ci(length)
            rows.append(
                {
                    "backend": backend,
                    "configuration": name,
                    "runs": len(episodes),
                    "learning episodes per run": f"{e:.0f} [{elo:.0f}, {ehi:.0f}]",
                    "steps per learning episode": f"{s:.1f} [{slo:.1f}, {shi:.1f}]",
                }
            )
    return pd.DataFrame(rows)


def headline(df: pd.DataFrame) -> pd.DataFrame:
    """Final-round test return (mean over Table I) of the default reward without noise, per seed."""
    sel = df[(df.reward == "default") & (df.noise == "none") & (df.phase == "test") & (df.metric == "return")]
    last = sel[sel.episode == sel.groupby(["backend", "seed"]).episode.transform("max")]
    return last.groupby(["backend", "seed"]).value.mean().rename("final test return").reset_index()


def timing(ms: list[dict]) -> pd.DataFrame:
    """Mean seconds per run, per engine and learner: training (wall, of it physics) and the final
    policy's evaluation in every engine."""
    done = [m for m in ms if m.get("status") == "completed"]
    rows = [
        {
            "backend": m["config"]["backend"],
            "learner": learner_of(m),
            "runs": 1,
            "wall": m["wall_seconds"],
            "physics": m["physics_seconds"],
            "evaluation": m.get("evaluation", {}).get("seconds", float("nan")),
        }
        for m in done
    ]
    if not rows:
        return pd.DataFrame()
    t = (
        pd.DataFrame(rows)
        .groupby(["backend", "learner"])
        .agg(
            runs=("runs", "sum"), wall=("wall", "mean"), physics=("physics", "mean"), evaluation=("evaluation", "mean")
        )
    )
    t["physics share"] = t.physics / t.wall
    return t.round(3).reset_index().astype({"runs": str})


def configuration_evaluations(root: Path, runs: dict[str, Path], ms: list[dict], configs) -> dict[str, pd.DataFrame]:
    """Each configuration's ascent runs' evaluation rows, by configuration name."""
    out = {}
    for config in configs:
        own = {m["run"]: runs[m["run"]] for m in ms if configuration_of([m]) == config and task_of(m) == DEFAULT_TASK}
        if own:
            out[config] = load_evaluations(root, own)
    return out


def learner_section(drawn: Path | None, by_learner: dict[str, pd.DataFrame]) -> list[str]:
    """Learners side by side: Fig. 5 with a line per learner, and folded, IQM and mean and the
    probability of improvement over PPO (:mod:`stairbench.analysis.learners`); the headline per
    learner is in the headline section."""
    agg, poi = by_learner["aggregates"], by_learner["improvement"]
    shown = agg.assign(
        **{
            stat: [
                f"{m:.3f} [{lo:.3f}, {hi:.3f}]" for m, lo, hi in zip(agg[stat], agg[f"{stat}_lo"], agg[f"{stat}_hi"])
            ]
            for stat in ("IQM", "mean")
        }
    )
    lines = figure(
        drawn,
        "fig5_learners",
        "Fig. 5 per learner (the same 10,000 steps and test time steps): learning "
        "R(tau) by episode, test R(tau) by time step",
    )
    lines += details(
        "IQM and mean of the final test R(tau) per learner, and the probability of improvement over "
        f"`{poi.Y.iloc[0] if len(poi) else 'PPO'}`",
        [
            md(shown[["backend", "reward", "configuration", "runs", "IQM", "mean"]], index=False),
            "",
            md(
                poi.assign(
                    **{
                        "P(X > Y)": [
                            f"{p:.2f} [{lo:.2f}, {hi:.2f}]" for p, lo, hi in zip(poi["P(X > Y)"], poi.lo, poi.hi)
                        ]
                    }
                )[["backend", "reward", "X", "Y", "runs", "P(X > Y)"]],
                index=False,
            )
            if len(poi)
            else "",
        ],
    )
    if "table" in by_learner and len(by_learner["table"]):
        lines += details(
            "Every learner and configuration side by side: Table I, the held-out grid in every engine, "
            "P(X > the paper's PPO)",
            [
                "Learning curves include each learner's own exploration (PPO's Gaussian, SAC's entropy, "
                "TD3's noise, if any); test rounds and evaluations are deterministic.",
                "",
                md(by_learner["table"], index=False),
            ],
        )
    return lines


def figure(drawn: Path | None, name: str, caption: str) -> list[str]:
    return [f"![{caption}](figures/{name}.png)", "", f"*{caption}*", ""] if was_drawn(drawn, name) else []


def paper_beside_ours(claims: pd.DataFrame, config: str, quantities: list[tuple[str, str, str]]) -> str:
    """A table of (claim key, what its number is, the paper's) with ours beside the paper's: one
    column per engine of ``config``, at its most runs, each cell the interval and the verdict."""
    rows = claims[(claims.configuration == config) & claims.evaluable]
    rows = rows[rows.seeds == rows.groupby("backend").seeds.transform("max")]
    engines = [e for e in ENGINE_ORDER if e in set(rows.backend)] + sorted(set(rows.backend) - set(ENGINE_ORDER))
    table = []
    for key, quantity, paper in quantities:
        line = {"quantity": quantity, "paper": paper}
        for e in engines:
            r = rows[(rows.claim == key) & (rows.backend == e)]
            line[f"{e} (n)"] = (
                (
                    f"{r.value.iloc[0]:.3g} [{r.ci_low.iloc[0]:.3g}, {r.ci_high.iloc[0]:.3g}] "
                    f"{SYMBOLS[r.verdict.iloc[0]]} ({r.seeds.iloc[0]})"
                )
                if len(r)
                else SYMBOLS["not measured"]
            )
        table.append(line)
    return md(pd.DataFrame(table), index=False)


def tables_summary(tables: dict[str, pd.DataFrame], backends: list[str]) -> list[str]:
    """One line per engine and table: the reading nearest the paper's means, and how near."""
    lines = []
    for backend in backends:
        for title, key in (("II", f"table2_learning_{backend}"), ("III", f"table3_testing_{backend}")):
            near = tables[f"{key}_closeness"]
            if not len(near):
                continue
            best = {m: g.iloc[0] for m, g in near.groupby("paper measure")}
            lines.append(
                f"- {backend}, Table {title}: nearest readings "
                + "; ".join(
                    f"{m}: *{b.reading}*, {b.measure}, {b['mean |ours - paper|, means']:.4f} from the paper's means"
                    for m, b in best.items()
                )
            )
    return lines


def tables_details(tables: dict[str, pd.DataFrame], backends: list[str]) -> list[str]:
    body = [
        "Under each reading (`analysis/tables.py`): *every episode*, mean ± std over every episode of every run",
        "(n = episodes); *converged*, one value per run (its last 20 learning episodes, or its last test round),",
        "mean ± std over runs (n = runs).  I at the centroid G and at the chassis origin; P/P_max over every step",
        "and over the steps while G is over the incline.  Nearness is the mean over the four noise levels of",
        "|ours - paper|; nearness is not correctness.",
        "",
    ]
    for backend in backends:
        for phase, title, paper in (("learning", "II", PAPER_TABLE_II), ("testing", "III", PAPER_TABLE_III)):
            key = f"table{2 if title == 'II' else 3}_{phase}_{backend}"
            body += [
                f"**{backend}, {phase} (ours)**",
                "",
                md(tables[key], index=False),
                "",
                f"**Paper, Table {title}**",
                "",
                md(paper_table(paper)),
                "",
                f"**{backend}, {phase}: nearness to the paper**",
                "",
                md(tables[f"{key}_closeness"], index=False) if len(tables[f"{key}_closeness"]) else "no readings",
                "",
            ]
    return body


@dataclass(frozen=True)
class Report:
    """What the sections of REPORT.md read: the main tree's runs and the analysis' products."""

    root: Path
    drawn: Path | None  # the figures' folder, None without figures
    ms: list[dict]  # the main configuration's manifests
    problems: list[str]  # the runs of the grid that are missing, failed or damaged
    df: pd.DataFrame  # the main configuration's rows
    name: str  # the main configuration
    frames: dict[str, pd.DataFrame]  # every configuration's rows, the main one's first
    variants: dict[str, Path] | None
    claims: pd.DataFrame  # every claim, configuration, engine and number of seeds
    grid: pd.DataFrame
    check: pd.DataFrame  # the projection from 10 seeds, checked at more
    tables: dict[str, pd.DataFrame]
    backends: list[str]
    aggregate: pd.DataFrame
    improvement: pd.DataFrame
    general: pd.DataFrame
    transfer: pd.DataFrame
    lost: pd.DataFrame
    all_ms: list[dict]  # every learner's manifests
    by_learner: dict[str, pd.DataFrame] | None


def report_lines(r: Report) -> list[str]:
    """REPORT.md: the verdicts first, then each part of the paper with its figure, the long tables folded."""
    return [line for section in SECTIONS for line in section(r)]


def intro_section(r: Report) -> list[str]:
    """The title, what was analysed, and any run the grid lacks."""
    root, ms, problems, df, name, variants, all_ms = r.root, r.ms, r.problems, r.df, r.name, r.variants, r.all_ms
    commits = sorted(
        {f"{m.get('git_commit', 'unknown')[:10]}{' (dirty)' if m.get('git_dirty') else ''}" for m in all_ms}
    )
    other_learners = pd.Series([learner_of(m) for m in all_ms if m not in ms]).value_counts()
    seeds = ", ".join(f"{b} {n}" for b, n in (df.groupby("backend").seed.max() + 1).items())
    lines = ["# stairbench report: which of the paper's claims hold, where, and how sure we are", ""]
    if problems:
        lines += (
            [
                f"**Incomplete: {len(problems)} runs of the grid are missing, failed or damaged; every figure "
                "below is computed without them.**",
                "",
            ]
            + [f"- {p}" for p in problems]
            + [""]
        )
    lines += [
        f"`stairbench analyze {root}`: {len(ms)} completed runs of the PPO configuration `{name}` "
        f"(seeds per condition: {seeds}),"
    ]
    if not other_learners.empty:
        lines.append(
            "and of other learners " + ", ".join(f"{n} of `{learner}`" for learner, n in other_learners.items()) + ","
        )
    lines.append(f"made at commit {', '.join(commits)}.")
    if variants:  # one per line: a list of trees grows past any line budget
        lines += ["Beside them, the variant trees:", ""] + [f"- `{v}` ({p})" for v, p in variants.items()] + [""]
    lines += [
        "The run (seed) is the unit: every interval is a 95% bootstrap over runs, stratified by condition.",
        "",
    ]
    others = sorted(
        {f"{r}-{n}" for r, n in df[["reward", "noise"]].drop_duplicates().itertuples(index=False)}
        - {c.name for c in PAPER_CONDITIONS}
    )
    if others:
        lines += [
            f"Conditions beyond the paper's six: {', '.join(others)}.  They appear in the learning-curve",
            "figures and the aggregates (IQM, probability of improvement over `default` at the same noise);",
            "they enter no claim, which are the paper's.",
            "",
        ]
    return lines


def verdicts_section(r: Report) -> list[str]:
    """The verdict grid first, then what holds, is contradicted or open everywhere."""
    drawn, name, all_claims, grid, check = r.drawn, r.name, r.claims, r.grid, r.check
    lines: list[str] = []
    lines += ["## The verdicts", "", LEGEND + ".", "", md(grid, index=False), ""]
    main_learner = all_claims[all_claims.configuration == name].learner.iloc[0]
    lines += [f"Each engine and {main_learner} configuration at its most runs:", ""]
    for title, items in summary_lists(all_claims[all_claims.learner == main_learner]).items():
        lines += [f"**What {title}:**", ""]
        lines += [f"- {item}" for item in items] or ["- none"]
        lines.append("")
    if all_claims.learner.nunique() > 1:
        per_learner = learner_verdicts(all_claims, REWARD_CLAIMS)
        lines += under_every_learner(per_learner)
        lines += details(
            "The reward claims per learner (each cell: its verdict in every engine and configuration, "
            "with their number, or the count of each)",
            [md(per_learner, index=False)],
        )
    lines += details(
        "How a verdict is reached, and what the runs needed assume",
        [
            "Each run is reduced to one number per claim (its docstring in",
            "`analysis/claims.py` says which); **holds** when the 95% interval over runs lies where the claim says,",
            "**contradicted** when it lies wholly where the claim says it should not, **inconclusive** otherwise.",
            "*Runs needed* assumes the per-run means and spreads stay as observed: each side of the interval",
            "shrinks as the square root of the runs (the normal, or Welch, approximation; Colas et al., 2018),",
            "and the count is the fewest runs per condition at which it would lie inside or wholly outside the",
            "claim's region.  `claims.csv` has every cell (`seeds`, `runs_needed`, `would_be`).",
        ],
    )
    lines += figure(
        drawn, "claims", "Every claim's interval at each engine's most runs, against the region where it holds"
    )
    if len(check):
        counts = check.outcome.str.split(" [(]").str[0].value_counts()
        lines += [
            f"**The projection, checked** ({', '.join(sorted(set(check.engine + ' ' + check.configuration)))}):",
            f"the runs needed as projected from 10 seeds, beside what {check.columns[5]} then decided: "
            + ", ".join(f"{n} {outcome}" for outcome, n in counts.items())
            + ".",
            "",
        ]
        lines += details("Claim by claim", [md(check, index=False)])
    return lines


def headline_section(r: Report) -> list[str]:
    """The headline: the default reward's final test return per seed against the paper's target."""
    df, name, by_learner = r.df, r.name, r.by_learner
    lines: list[str] = []
    head = headline(df)
    lines += [
        "## Headline: the final test return of the default reward without noise",
        "",
        "Mean over the Table I staircases at the last test round, per seed; the paper's target: at least 0.9 in",
        "2 of its 3 seeds (0-2).",
        "",
    ]
    for backend, g in head.groupby("backend"):
        first = g[g.seed < PAPER_SEEDS]
        n = int((first["final test return"] >= 0.9).sum())
        lines.append(
            f"- {backend}: {n} of seeds 0-{len(first) - 1} reach 0.9 -> "
            f"**{'holds' if n >= 2 else 'does not hold'}**"
            + (f"; {int((g['final test return'] >= 0.9).sum())} of all {len(g)} seeds" if len(g) > len(first) else "")
        )
    lines.append("")
    if by_learner is not None:
        others = by_learner["headline"][by_learner["headline"].configuration != name]
        each: list[str] = []
        for config, g in others.groupby("configuration", sort=False):
            each.append(f"- `{config}`:")
            each += [
                f"  - {r[0]}, seeds 0-2: {r[2]} reach 0.9 -> **{r[3]}** (all seeds: {r[4]}, mean {r[5]})"
                for r in g.itertuples(index=False)
            ]
        lines += details("The headline under every other learner and configuration", each)
    lines += details("Per seed", [md(head, index=False)])
    return lines


def table_one_section(r: Report) -> list[str]:
    """The evaluation staircases, Table I, for this robot."""
    tables = r.tables
    lines: list[str] = []
    lines += [
        "## Table I: the evaluation staircases for this robot",
        "",
        md(tables["table1_staircases"], index=False),
        "",
    ]
    return lines


def learning_section(r: Report) -> list[str]:
    """Figs. 5 and 8: learning and testing, the paper beside ours, and convergence."""
    drawn, name, frames, all_claims, by_learner = r.drawn, r.name, r.frames, r.claims, r.by_learner
    lines: list[str] = []
    lines += [
        "## Learning and testing (Figs. 5 and 8)",
        "",
        f"Paper: the policies converge around {PAPER_CONVERGENCE} episodes, the mean return rising from about 0.5",
        "to about 1, the max bands at the maximum return after 100 episodes (Fig. 5a); test returns rise (Fig. 5b).",
        f"Ours under `{name}`, each engine at its most runs:",
        "",
        paper_beside_ours(
            all_claims,
            name,
            [
                ("convergence-175", "convergence [episodes]", f"~{PAPER_CONVERGENCE}"),
                ("return-0.5-to-1", "end of the smoothed learning R(tau)", "~1 (from ~0.5)"),
                ("max-band-1-by-100", "lowest max band at episode 100", "~1"),
                ("test-return-rises", "test R(tau), last minus first round", "rises"),
            ],
        ),
        "",
    ]
    lines += figure(
        drawn,
        "fig5_return",
        "Fig. 5: R(tau) of Eq. 4 in learning (EMA 0.95) and testing (EMA 0.8), mean and min-max band over runs",
    )
    lines += figure(drawn, "fig5a_configurations", "Fig. 5a under each PPO configuration")
    if by_learner is not None:
        lines += learner_section(drawn, by_learner)
    lines += figure(drawn, "fig5_shaped_return", "The shaped return each policy was trained on")
    lines += [
        "Paper: high noise slows convergence but reaches the same return; low and medium noise converge",
        "like no noise; high noise lowers the test return (Fig. 8).  Ours:",
        "",
        paper_beside_ours(
            all_claims,
            name,
            [
                ("high-noise-slower", "convergence, high minus no noise [episodes]", "> 0"),
                ("high-noise-same-final", "final learning R(tau), high minus no noise", "~0"),
                ("low-medium-noise-alike", "convergence, low/medium minus no noise [episodes]", "~0"),
                ("high-noise-hurts-tests", "final test R(tau), high minus no noise", "< 0"),
            ],
        ),
        "",
    ]
    lines += figure(drawn, "fig8_return_noise", "Fig. 8: R(tau) under the four noise levels")
    lines += [
        "### Convergence in episodes and in time steps",
        "",
        f"Paper: ~{PAPER_CONVERGENCE} episodes (band {list(CONVERGENCE_BAND)}), at its {PAPER_STEPS_PER_EPISODE} "
        f"steps per episode ~{PAPER_CONVERGENCE * PAPER_STEPS_PER_EPISODE:,} steps.  Ours, mean [95% interval] "
        "over runs:",
        "",
        md(pooled_convergence(frames), index=False),
        "",
    ]
    lines += details(
        "Per reward, and the episodes per run (paper: ~250 of ~40 steps)",
        [md(convergence_table(frames), index=False), "", md(episode_counts(frames), index=False)],
    )
    return lines


def safety_section(r: Report) -> list[str]:
    """Figs. 6 and 7, Tables II and III: instability and traction."""
    drawn, name, all_claims, tables, backends = r.drawn, r.name, r.claims, r.tables, r.backends
    lines: list[str] = []
    lines += [
        "## Safety and traction (Figs. 6 and 7, Tables II and III)",
        "",
        "Paper: instability rises after episode 100; by the end SP is the least stable and NESM no safer than",
        "the default (Fig. 6); SP keeps the highest P/P_max (Fig. 7).  Ours:",
        "",
        paper_beside_ours(
            all_claims,
            name,
            [
                ("instability-rises-after-100", "I after minus before episode 100 [m], at G", "> 0"),
                ("instability-rises-after-100-chassis", "the same at the chassis origin [m]", "> 0"),
                ("sp-least-stable", "final I, SP minus the others [m]", "> 0"),
                ("nesm-not-safer", "final I, NESM minus default [m]", "~0"),
                ("sp-highest-projection", "final P/P_max in learning, SP minus the others", "> 0"),
                ("sp-highest-projection-test", "final P/P_max in tests, SP minus the others", "> 0"),
            ],
        ),
        "",
    ]
    lines += figure(drawn, "fig6_instability", "Fig. 6: instability I at the centroid G")
    lines += figure(drawn, "fig6_instability_chassis", "Fig. 6 on the chassis origin's I")
    lines += figure(drawn, "fig7_projection", "Fig. 7: projection P/P_max")
    lines += ["Tables II and III under eight readings per engine (`tables/table2_*`, `tables/table3_*`):", ""]
    lines += [*tables_summary(tables, backends), ""]
    lines += details("Tables II and III, every reading, beside the paper's", tables_details(tables, backends))
    return lines


def aggregates_section(r: Report) -> list[str]:
    """rliable's aggregates of the final test return per run."""
    drawn, aggregate, improvement = r.drawn, r.aggregate, r.improvement
    lines: list[str] = []
    lines += ["## Aggregates (rliable): the final test return per run", ""]
    lines += [
        f"{len(aggregate)} engine and condition cells; IQM and mean over runs with 95% bootstrap intervals",
        "(`tables/aggregates.md`); the probability that a run of reward X ends higher than a run of Y",
        "(`tables/improvement.csv`).",
        "",
    ]
    lines += figure(drawn, "aggregates", "IQM and mean of the final test return, with 95% intervals over runs")
    lines += details(
        "The aggregates and the probabilities of improvement",
        [md(aggregate, index=False), "", md(improvement, index=False)],
    )
    return lines


def transfer_section(r: Report) -> list[str]:
    """Generalisation to the held-out grid and transfer between engines."""
    drawn, general, transfer, lost = r.drawn, r.general, r.transfer, r.lost
    lines: list[str] = []
    lines += [
        "## Generalisation and sim-to-sim transfer",
        "",
        "Each final policy, deterministic, on the held-out grid (none of it a Table I staircase) and in every",
        "engine.  The loss in transfer pairs each run with itself: the same policy's figure in the other",
        "engine minus its figure in its own.",
        "",
    ]
    lines += figure(drawn, "transfer", "Success rate of each engine's policies in every engine")
    lines += details(
        "Generalisation to unseen staircases, per engine",
        [md(summarise(general).reset_index(), index=False) if len(general) else "no policies"],
    )
    lines += details(
        "Transfer: the change in each pair of engines, and the default reward's matrix",
        [transfer_lines(lost), "", transfer_default(transfer)],
    )
    return lines


def wall_time_section(r: Report) -> list[str]:
    """Wall time per run, the versions, and every claim in full."""
    name, all_claims, all_ms = r.name, r.claims, r.all_ms
    versions = r.ms[0].get("versions", {})
    lines: list[str] = []
    lines += [
        "## Wall time per run",
        "",
        "Mean seconds per run: training (of it physics), then the final policy's evaluation in every engine.",
        "",
        md(timing(all_ms), index=False) if all_ms else "",
        "",
        f"Machine: {platform.platform()}, {platform.machine()}.",
        "",
    ]
    lines += details("Package versions", [", ".join(f"{k} {v}" for k, v in versions.items())])
    lines += details(
        f"Every claim of `{name}` at each engine's most runs",
        [
            md(
                all_claims[
                    (all_claims.configuration == name)
                    & (all_claims.seeds == all_claims.groupby(["configuration", "backend"]).seeds.transform("max"))
                ][
                    [
                        "backend",
                        "text",
                        "reading",
                        "where",
                        "runs",
                        "value",
                        "ci_low",
                        "ci_high",
                        "verdict",
                        "runs_needed",
                        "detail",
                    ]
                ],
                index=False,
            )
        ],
    )
    return lines


SECTIONS = (
    intro_section,
    verdicts_section,
    headline_section,
    table_one_section,
    learning_section,
    safety_section,
    aggregates_section,
    transfer_section,
    wall_time_section,
)


@dataclass(frozen=True)
class Products:
    """Ascent's own products, beyond every task's (:class:`~stairbench.analysis.pipeline.Analysed`)."""

    aggregate: pd.DataFrame
    improvement: pd.DataFrame
    check: pd.DataFrame  # the projection from 10 seeds, checked at more
    by_learner: dict[str, pd.DataFrame] | None


def extras(a: Analysed, worker: FigureWorker | None) -> Products:
    """The claims under the paper's protocol (3 seeds), the claims and configurations figures,
    the aggregates, the comparison of learners and the check of the projections."""
    per_engine = (a.df.groupby("backend").seed.max() + 1).to_dict()
    if int(a.df.seed.max()) + 1 > PAPER_SEEDS:  # the paper's protocol: every engine at its first 3 seeds
        paper_protocol = a.claims[a.claims.seeds == PAPER_SEEDS].drop(columns="seeds")
        order = {config: i for i, config in enumerate(a.frames)}
        paper_protocol = paper_protocol.sort_values(
            ["configuration", "backend"], kind="stable", key=lambda c: c.map(order) if c.name == "configuration" else c
        )
        paper_protocol.to_csv(a.where / f"claims_{PAPER_SEEDS}seeds.csv", index=False)
    if worker and a.drawn:
        at_most_runs = a.claims.seeds == a.claims.backend.map(per_engine)
        main_claims = a.claims[(a.claims.configuration == a.name) & at_most_runs]
        worker.draw(claims_figure, main_claims, a.drawn / "claims.png")
        worker.draw(
            configuration_overlay,
            {c: f for c, f in a.frames.items() if a.learners[c] == a.main},
            a.drawn / "fig5a_configurations.png",
        )
    aggregate, improvement = write_aggregates(a.df, a.where / "tables", a.drawn)
    compared = {c: f for c, f in a.frames.items() if c == a.name or c in a.others or c in a.variant_evaluations}
    evaluations = {**configuration_evaluations(a.root, a.all_runs, a.all_ms, compared), **a.variant_evaluations}
    by_learner = (
        compare_learners(compared, a.learners, a.where / "tables", a.drawn, evaluations) if len(compared) > 1 else None
    )
    check = projection_check(a.claims)
    if len(check):
        check.to_csv(a.where / "tables" / "projection_check.csv", index=False)
    return Products(aggregate, improvement, check, by_learner)


def report(a: Analysed, p: Products) -> TaskReport:
    """REPORT.md, which is the main one: ascent is the paper's task."""
    context = Report(
        a.root, a.drawn, a.ms, a.problems, a.df, a.name, a.frames, a.variants, a.claims, a.grid, p.check, a.tables,
        a.backends, p.aggregate, p.improvement, a.general, a.transfer, a.lost, a.all_ms, p.by_learner,
    )  # fmt: skip
    return TaskReport(report_lines(context))


ANALYSIS = TaskAnalysis(
    figures=write_figures,
    claims=claims_at_every_level,
    report=report,
    extras=extras,
    beside_paper=True,
)
