"""``stairbench analyze RUNS``: tables, figures, claims, generalisation and REPORT.md."""

from __future__ import annotations

import importlib
import platform
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from stairbench.analysis.aggregates import write_aggregates
from stairbench.analysis.claims import (
    CHASSIS_I,
    CONVERGENCE_BAND,
    PAPER_CONVERGENCE,
    PAPER_STEPS_PER_EPISODE,
    REWARD_CLAIMS,
    REWARDS,
    convergence,
    evaluate_claims,
)
from stairbench.analysis.figures import FigureWorker, claims_figure, configuration_overlay, use_theme, write_figures
from stairbench.analysis.generalisation import generalisation, summarise
from stairbench.analysis.learners import compare_learners
from stairbench.analysis.tables import PAPER_TABLE_II, PAPER_TABLE_III, paper_table, write_tables
from stairbench.analysis.transfer import FIGURES as TRANSFER_FIGURES
from stairbench.analysis.transfer import cell, write_transfer
from stairbench.analysis.verdicts import (
    ENGINE_ORDER,
    LEGEND,
    SYMBOLS,
    learner_verdicts,
    projection_check,
    summary_lists,
    under_every_learner,
    verdict_grid,
)
from stairbench.benchmark.conditions import PAPER_CONDITIONS, grid
from stairbench.benchmark.learners import DEFAULT_LEARNER
from stairbench.benchmark.stats import mean_ci, stratified_mean_ci
from stairbench.benchmark.store import load_evaluations, scan_tree
from stairbench.benchmark.tasks import DEFAULT_TASK, TASKS, get_task

PAPER_SEEDS = 3  # the paper's protocol: three training repetitions per condition


class IncompleteResults(ValueError):
    """A results tree that lacks, or holds damaged or failed, runs of its grid."""


def learner_of(manifest: dict) -> str:
    return manifest["config"].get("learner", DEFAULT_LEARNER)


def task_of(manifest: dict) -> str:
    return manifest["config"].get("task", DEFAULT_TASK)


def expected_runs(manifests: list[dict]) -> list:
    """The grid a tree's runs belong to: for PPO, the task's ``paper`` conditions in every engine
    found; for another learner, the paper's three rewards without noise and the task's own
    (``Task.rewards``) and any other condition it has; each task, engine and learner with as
    many seeds as its highest seed found (DART's PPO baselines have 3 seeds, MuJoCo's 30)."""
    specs = []
    for task, learner in sorted({(task_of(m), learner_of(m)) for m in manifests}):
        own = [m for m in manifests if learner_of(m) == learner and task_of(m) == task]
        rewards = [*REWARDS, *get_task(task).rewards]
        conditions = (
            ["paper"]
            if learner == DEFAULT_LEARNER
            else list(
                dict.fromkeys([*rewards, *sorted(f"{m['config']['reward']}-{m['config']['noise']}" for m in own)])
            )
        )
        for backend in sorted({m["config"]["backend"] for m in own}):
            seeds = max(m["config"]["seed"] for m in own if m["config"]["backend"] == backend) + 1
            specs += grid([backend], conditions, seeds, own[0]["config"]["steps"], learner, task)
    return specs


def in_task(line: str, root: Path, task: str) -> bool:
    """Whether a damaged or failed run's line (its directory first) is under ``task``'s part of the tree."""
    if task != DEFAULT_TASK:
        return line.startswith(str(root / get_task(task).path_prefix))
    return not any(line.startswith(str(root / get_task(t).path_prefix)) for t in TASKS if t != DEFAULT_TASK)


def scanned(root: Path):
    """The tree under ``root``, every run verified once; a run that is not its path's is refused,
    whatever is allowed."""
    tree = scan_tree(root)
    tree.check(allow_incomplete=True)
    return tree


def inventory(root: Path, task: str = DEFAULT_TASK, tree=None) -> tuple[dict[str, Path], list[dict], list[str]]:
    """Verified completed runs of ``task``, their manifests, and one line per run of the expected
    grid (:func:`expected_runs`) that is missing, failed or damaged; ``tree``: the root's
    :func:`scanned` tree, when the caller has it already."""
    tree = tree or scanned(root)
    manifests = [m for m in tree.manifests.values() if task_of(m) == task]
    runs = {m["run"]: tree.runs[m["run"]] for m in manifests}
    damaged = [p for p in tree.damaged if in_task(p, root, task)]
    failed = [p for p in tree.failed if in_task(p, root, task)]
    problems = [f"damaged: {p}" for p in damaged] + [f"failed: {p}" for p in failed]
    flagged = {line.split(":", 1)[0] for line in damaged} | {line.split(" (", 1)[0] for line in failed}
    if not manifests:
        raise FileNotFoundError(
            f"no completed {task} runs under {root}" + (": " + "; ".join(problems) if problems else "")
        )
    for spec in expected_runs(manifests):
        if spec.relpath not in runs and str(root / spec.relpath) not in flagged:
            problems.append(f"missing: {root / spec.relpath}")
    return runs, manifests, problems


def load_tree(
    root: Path, allow_incomplete: bool, task: str = DEFAULT_TASK, tree=None
) -> tuple[dict[str, Path], list[dict], list[str], pd.DataFrame]:
    """A verified tree's runs of ``task``, manifests, problems and tidy rows, with each row's
    ``learner``, in today's readings: a tree made before I moved to the centroid has I at the
    chassis origin only, so its ``instability`` rows are that reading (``instability_chassis``),
    and it has no centroid I."""
    runs, ms, problems = inventory(root, task, tree)
    if problems and not allow_incomplete:
        raise IncompleteResults(
            f"{root} is incomplete or damaged ({len(problems)} runs); fix or rerun them, "
            "or pass --allow-incomplete:\n  " + "\n  ".join(problems)
        )
    learners = {m["run"]: learner_of(m) for m in ms}
    df = pd.concat(
        [pd.read_csv(d / "metrics.csv").assign(learner=learners[run]) for run, d in runs.items()], ignore_index=True
    )
    if not (df.metric == CHASSIS_I).any():
        df["metric"] = df.metric.replace({"instability": CHASSIS_I})
    return runs, ms, problems, df


def configuration_of(ms: list[dict]) -> str:
    """The PPO configuration a tree's manifests name (``config_name``), or ``unnamed``."""
    names = sorted({m.get("config_name") or "unnamed" for m in ms})
    return "+".join(names)


def parse_variant(text: str) -> tuple[str, Path]:
    """``NAME=DIR`` from the command line."""
    name, sep, path = text.partition("=")
    if not sep or not name or not path:
        raise ValueError(f"--variant takes NAME=DIR (for example ppo-sb3=results/variants/ppo-sb3), got {text!r}")
    return name, Path(path)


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


def transfer_lines(lost: pd.DataFrame, measures: dict = TRANSFER_FIGURES) -> str:
    if lost.empty:
        return "one engine only: nothing to transfer to"
    lines = []
    for r in lost.to_dict(orient="records"):
        changes = ", ".join(
            f"{label} change {cell(r[f'{f} change'], r[f'{f} change_lo'], r[f'{f} change_hi'])}"
            for f, label in measures.items()
        )
        lines.append(f"- trained in {r['train']}, tested in {r['test']}, {r['set']} ({r['runs']} runs): {changes}")
    return "\n".join(lines)


def transfer_default(transfer: pd.DataFrame, measures: dict = TRANSFER_FIGURES) -> str:
    sel = transfer[transfer.condition == "default-none"]
    if sel.empty:
        return "no default/none runs"
    labels = {"success": "success", **{f: label for f, label in measures.items() if f != "success"}}
    shown = sel[["train", "test", "set", "runs"]].assign(
        **{labels[f]: [cell(*v) for v in zip(sel[f], sel[f"{f}_lo"], sel[f"{f}_hi"])] for f in measures}
    )
    return md(shown, index=False)


def md(df: pd.DataFrame, index: bool = True) -> str:
    return df.to_markdown(index=index, floatfmt=".3f")


LEVELS = (PAPER_SEEDS, 10)  # claims are also decided on the first 3 (the paper's) and 10 seeds of a larger tree


def claims_at_every_level(frame: pd.DataFrame, config: str, claims=None) -> pd.DataFrame:
    """The claims (default: the paper's) of each engine at all of its seeds and at each of LEVELS
    below that (column ``seeds``)."""
    per_engine = (frame.groupby("backend").seed.max() + 1).to_dict()
    parts = [evaluate_claims(frame, claims=claims).assign(seeds=lambda d: d.backend.map(per_engine))]
    for level in LEVELS:
        if any(n > level for n in per_engine.values()):
            rows = evaluate_claims(frame, seeds=level, claims=claims)
            parts.append(rows[rows.backend.map(per_engine) > level].assign(seeds=level))
    return pd.concat(parts, ignore_index=True).assign(configuration=config)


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


def details(summary: str, body: list[str]) -> list[str]:
    """A folded block: one summary line in the reading part, the body for whoever opens it."""
    return ["<details>", f"<summary>{summary}</summary>", "", *body, "", "</details>", ""]


def was_drawn(drawn: Path | None, name: str) -> bool:
    """Whether this analysis drew ``name`` in its ``drawn`` folder (None: it drew none, so an image
    an earlier analysis left there is not shown)."""
    return drawn is not None and (drawn / f"{name}.png").exists()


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


def split_learners(runs: dict[str, Path], ms: list[dict], df: pd.DataFrame):
    """The main learner (PPO, or the tree's only learner) with its runs, manifests and rows, and
    the rows of each other learner, keyed by its configuration's name, with the learner."""
    learners = sorted(df.learner.unique())
    main = DEFAULT_LEARNER if DEFAULT_LEARNER in learners else learners[0]
    mine = [m for m in ms if learner_of(m) == main]
    others = {
        configuration_of([m for m in ms if learner_of(m) == learner]): (
            learner,
            df[df.learner == learner].drop(columns="learner"),
        )
        for learner in learners
        if learner != main
    }
    main_runs = {m["run"]: runs[m["run"]] for m in mine}
    return main, main_runs, mine, df[df.learner == main].drop(columns="learner"), others


def analyze(
    root: Path,
    out: Path,
    allow_incomplete: bool = False,
    variants: dict[str, Path] | None = None,
    figures: bool = True,
    calibration: Path = Path("results/calibration"),
) -> Path:
    """Tables, figures, claims and REPORT.md from the files of ``root`` and of each variant tree
    (another PPO configuration's runs, named); steps no engine.  The paper's tables and figures are
    made of the main learner's runs (PPO's); every learner's runs enter the claims, under their
    configuration's name, and the comparison of learners.  Without ``figures`` (nine tenths of an
    analysis' time) every table, claim and REPORT.md is written the same, without its images.
    ``calibration``: the folder of ``stairbench calibrate``'s files that a task's report reads
    (descent's fixed postures), wherever the report is written."""
    tree = scanned(root)
    all_runs, all_ms, problems, everything = load_tree(root, allow_incomplete, tree=tree)
    main, runs, ms, df, others = split_learners(all_runs, all_ms, everything)
    drawn = out / "figures" if figures else None
    worker = FigureWorker() if drawn else None
    if worker and drawn:  # the paper's figures, on the other core while the claims are computed
        drawn.mkdir(parents=True, exist_ok=True)  # this process draws into it too, before the worker may
        worker.draw(write_figures, df, drawn)
        use_theme()
    name = configuration_of(ms)
    frames, learners = {name: df}, {name: main}
    for variant, path in (variants or {}).items():
        if variant in frames:
            raise ValueError(
                f"variant name {variant!r} is taken by {'the main tree' if variant == name else 'another'}"
            )
        rows = load_tree(path, allow_incomplete)[3]
        frames[variant], learners[variant] = rows.drop(columns="learner"), str(rows.learner.iloc[0])
    for config, (learner, frame) in others.items():
        if config in frames:
            raise ValueError(f"configuration {config!r} of learner {learner!r} has the name of a variant tree")
        frames[config], learners[config] = frame, learner
    all_claims = pd.concat(
        [claims_at_every_level(frame, config).assign(learner=learners[config]) for config, frame in frames.items()],
        ignore_index=True,
    ).assign(task=DEFAULT_TASK)
    per_engine = (df.groupby("backend").seed.max() + 1).to_dict()
    main_claims = all_claims[
        (all_claims.configuration == name) & (all_claims.seeds == all_claims.backend.map(per_engine))
    ]
    out.mkdir(parents=True, exist_ok=True)
    tables = write_tables(df, out / "tables")
    all_claims.to_csv(out / "claims.csv", index=False)
    if int(df.seed.max()) + 1 > PAPER_SEEDS:  # the paper's protocol: every engine at its first 3 seeds
        paper_protocol = all_claims[all_claims.seeds == PAPER_SEEDS].drop(columns="seeds")
        order = {config: i for i, config in enumerate(frames)}
        paper_protocol = paper_protocol.sort_values(
            ["configuration", "backend"], kind="stable", key=lambda c: c.map(order) if c.name == "configuration" else c
        )
        paper_protocol.to_csv(out / f"claims_{PAPER_SEEDS}seeds.csv", index=False)
    if worker and drawn:
        worker.draw(claims_figure, main_claims, drawn / "claims.png")
        worker.draw(
            configuration_overlay,
            {c: f for c, f in frames.items() if learners[c] == main},
            drawn / "fig5a_configurations.png",
        )
    aggregate, improvement = write_aggregates(df, out / "tables", drawn)
    compared = {c: f for c, f in frames.items() if c == name or c in others}
    by_learner = (
        compare_learners(
            compared, learners, out / "tables", drawn, configuration_evaluations(root, all_runs, all_ms, compared)
        )
        if others
        else None
    )
    evaluations = load_evaluations(root, runs)
    general = generalisation(evaluations)
    general.to_csv(out / "generalisation.csv", index=False)
    transfer, lost = write_transfer(evaluations, out / "tables", drawn)
    grid = verdict_grid(all_claims)
    grid.to_csv(out / "tables" / "verdicts.csv", index=False)
    check = projection_check(all_claims)
    if len(check):
        check.to_csv(out / "tables" / "projection_check.csv", index=False)
    backends = sorted(df.backend.unique())
    if worker:
        worker.wait()  # the report links the figures it finds
    context = Report(
        root, drawn, ms, problems, df, name, frames, variants, all_claims, grid, check, tables, backends,
        aggregate, improvement, general, transfer, lost, all_ms, by_learner,
    )  # fmt: skip
    lines = report_lines(context)
    for task in sorted({task_of(m) for m in tree.manifests.values()} - {DEFAULT_TASK}):
        own = get_task(task).analysis  # the task's own analysis module: its section and its report
        if own:
            at = lines.index("## Wall time per run")
            lines[at:at] = importlib.import_module(own).analyze(root, out, allow_incomplete, tree, figures, calibration)
    report = out / "REPORT.md"
    report.write_text("\n".join(lines) + "\n")
    return report


def problems_lines(problems: list[str]) -> list[str]:
    return [f"- {p}" for p in problems] + ([""] if problems else [])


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
    lines += [
        f"made at commit {', '.join(commits)}"
        + (
            "; beside them the variant trees " + ", ".join(f"`{v}` ({p})" for v, p in variants.items())
            if variants
            else ""
        )
        + ".",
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
    if by_learner is not None:
        others = by_learner["headline"][by_learner["headline"].configuration != name]
        for config, g in others.groupby("configuration", sort=False):
            lines.append(f"- learner `{config}`:")
            lines += [
                f"  - {r[0]}, seeds 0-2: {r[2]} reach 0.9 -> **{r[3]}** (all seeds: {r[4]}, mean {r[5]})"
                for r in g.itertuples(index=False)
            ]
    lines += ["", *details("Per seed", [md(head, index=False)])]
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
