"""``stairbench analyze RUNS``: one analysis for every task.

Each task's runs go through the same steps, in this order (:func:`analyze_task`): load and
verify them; split the main learner (PPO) from the others; draw the task's figures on the other
core; decide its claims for every configuration (the main one, each variant tree's, each other
learner's) at every level of runs; write Tables II and III, the claims, the verdict grid, the
generalisation and the transfer tables.  What differs between tasks is declared once, in the
``ANALYSIS`` (a :class:`TaskAnalysis`) of the module that ``Task.analysis`` names: ascent's is
:mod:`stairbench.analysis.ascent`, descent's :mod:`stairbench.analysis.descent`.  A task without
one gets :data:`GENERIC`: the paper's figures and claims, and a short section.

Each robot's runs of a task are analysed apart, as a part of their own: a robot is not pooled with
another.  The main part (ascent, the default robot) writes ``<out>/``; every other part writes
``<out>/<task>/<robot>/`` (each name left out where it is the default), with its own REPORT.md
there.  In the main one, a task of several robots gets one section for all of them (what their
claims share, where they differ, and cross-robot transfer); a task of one other robot, a short
section of its own.  Nothing here steps an engine.
"""

from __future__ import annotations

import dataclasses
import importlib
import textwrap
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from stairbench.analysis import robots as cross_robot
from stairbench.analysis.claims import CHASSIS_I, REWARDS, evaluate_claims
from stairbench.analysis.figures import FigureWorker, use_theme, write_figures
from stairbench.analysis.generalisation import generalisation
from stairbench.analysis.studies import INTRO as STUDIES_INTRO
from stairbench.analysis.studies import studies
from stairbench.analysis.tables import write_tables
from stairbench.analysis.transfer import FIGURES as TRANSFER_FIGURES
from stairbench.analysis.transfer import cell, write_transfer
from stairbench.analysis.verdicts import LEGEND, listed, summary_lines, verdict_grid
from stairbench.benchmark.conditions import grid
from stairbench.benchmark.learners import DEFAULT_LEARNER, get_learner
from stairbench.benchmark.store import load_evaluations, load_robot_evaluations, scan_tree
from stairbench.benchmark.tasks import DEFAULT_TASK, TASKS, get_task
from stairbench.core.robots import DEFAULT_ROBOT_NAME, ROBOTS
from stairbench.core.spec import RobotSpec

PAPER_SEEDS = 3  # the paper's protocol: three training repetitions per condition
LEVELS = (PAPER_SEEDS, 10)  # claims are also decided on the first 3 (the paper's) and 10 seeds of a larger tree
HEADLINE = "default-none"  # the paper's headline condition, asked at more seeds than the rest
MAIN_SECTION_BEFORE = "## Wall time per run"  # where the main report takes each other task's section


class IncompleteResults(ValueError):
    """A results tree that lacks, or holds damaged or failed, runs of its grid."""


def learner_of(manifest: dict) -> str:
    return manifest["config"].get("learner", DEFAULT_LEARNER)


def task_of(manifest: dict) -> str:
    return manifest["config"].get("task", DEFAULT_TASK)


def robot_of(manifest: dict) -> str:
    return manifest["config"].get("robot_name", DEFAULT_ROBOT_NAME)


MAIN_PART = (DEFAULT_TASK, DEFAULT_ROBOT_NAME)


def part_prefix(task: str, robot: str) -> str:
    """Where a part's runs lie in a tree, and its files in an analysis: ``[<task>/][<robot>/]``."""
    return get_task(task).path_prefix + ("" if robot == DEFAULT_ROBOT_NAME else f"{robot}/")


def owes_the_paper_grid(learner: str, robot: str, own: list[dict]) -> bool:
    """Whether runs owe the task's whole ``paper`` grid: PPO's on the default robot under a
    configuration PPO registers (``ppo2``, ``sb3``; a manifest older than ``config_name`` is one of
    them).  Under a configuration from a file, a tuned one for example, PPO owes what every other
    learner owes."""
    if learner != DEFAULT_LEARNER or robot != DEFAULT_ROBOT_NAME:
        return False
    registered = get_learner(learner).configs
    return all(m.get("config_name") is None or m["config_name"] in registered for m in own)


def expected_runs(manifests: list[dict]) -> list:
    """The grid a tree's runs belong to: for runs that owe it (:func:`owes_the_paper_grid`), the
    task's ``paper`` conditions in every engine found; for another learner, robot or configuration,
    the paper's three rewards without noise and the task's own (``Task.rewards``) and any other
    condition it has.  Each task, robot, engine and learner owes as many seeds as its highest seed
    found (DART's PPO baselines have 3 seeds, MuJoCo's 30), except that the headline condition
    (``HEADLINE``) may have more than the others, which then owe as many as the most among them
    (the headline is asked at 10 seeds in every engine, the rest at 3 in some)."""
    specs = []
    for task, robot, learner in sorted({(task_of(m), robot_of(m), learner_of(m)) for m in manifests}):
        own = [m for m in manifests if (task_of(m), robot_of(m), learner_of(m)) == (task, robot, learner)]
        rewards = [*REWARDS, *get_task(task).rewards]
        conditions = (
            ["paper"]
            if owes_the_paper_grid(learner, robot, own)
            else list(dict.fromkeys([*rewards, *sorted(condition_of(m) for m in own)]))
        )
        for backend in sorted({m["config"]["backend"] for m in own}):
            found = [m for m in own if m["config"]["backend"] == backend]
            seeds = max(m["config"]["seed"] for m in found) + 1
            rest = [m["config"]["seed"] for m in found if condition_of(m) != HEADLINE]
            others = max(rest) + 1 if rest else seeds
            specs += [
                spec
                for spec in grid([backend], conditions, seeds, own[0]["config"]["steps"], learner, task, robot)
                if spec.condition.name == HEADLINE or spec.seed < others
            ]
    return specs


def condition_of(manifest: dict) -> str:
    return f"{manifest['config']['reward']}-{manifest['config']['noise']}"


def in_part(line: str, root: Path, task: str, robot: str = DEFAULT_ROBOT_NAME) -> bool:
    """Whether a damaged or failed run's line (its directory first) is under the part of ``task``
    and ``robot`` of the tree: under its prefix, and not under a longer prefix of another part."""
    own = part_prefix(task, robot)
    others = [part_prefix(t, r) for t in TASKS for r in ROBOTS if (t, r) != (task, robot)]
    return line.startswith(f"{root}/{own}") and not any(
        len(o) > len(own) and o.startswith(own) and line.startswith(f"{root}/{o}") for o in others
    )


def scanned(root: Path):
    """The tree under ``root``, every run verified once; a run that is not its path's is refused,
    whatever is allowed."""
    tree = scan_tree(root)
    tree.check(allow_incomplete=True)
    return tree


def parts_in(tree) -> list[tuple[str, str]]:
    """The (task, robot) parts a scanned tree has runs of, the main part (ascent, the default robot) first."""
    parts = {(task_of(m), robot_of(m)) for m in tree.manifests.values()}
    return sorted(parts, key=lambda part: (part != MAIN_PART, part[0] != DEFAULT_TASK, part))


def inventory(
    root: Path, task: str = DEFAULT_TASK, tree=None, robot: str = DEFAULT_ROBOT_NAME
) -> tuple[dict[str, Path], list[dict], list[str]]:
    """Verified completed runs of ``task`` and ``robot``, their manifests, and one line per run of
    the expected grid (:func:`expected_runs`) that is missing, failed or damaged; ``tree``: the
    root's :func:`scanned` tree, when the caller has it already."""
    tree = tree or scanned(root)
    manifests = [m for m in tree.manifests.values() if (task_of(m), robot_of(m)) == (task, robot)]
    runs = {m["run"]: tree.runs[m["run"]] for m in manifests}
    damaged = [p for p in tree.damaged if in_part(p, root, task, robot)]
    failed = [p for p in tree.failed if in_part(p, root, task, robot)]
    problems = [f"damaged: {p}" for p in damaged] + [f"failed: {p}" for p in failed]
    flagged = {line.split(":", 1)[0] for line in damaged} | {line.split(" (", 1)[0] for line in failed}
    if not manifests:
        raise FileNotFoundError(
            f"no completed {task} runs{'' if robot == DEFAULT_ROBOT_NAME else f' of robot {robot}'} under {root}"
            + (": " + "; ".join(problems) if problems else "")
        )
    for spec in expected_runs(manifests):
        if spec.relpath not in runs and str(root / spec.relpath) not in flagged:
            problems.append(f"missing: {root / spec.relpath}")
    return runs, manifests, problems


def load_tree(
    root: Path, allow_incomplete: bool, task: str = DEFAULT_TASK, tree=None, robot: str = DEFAULT_ROBOT_NAME
) -> tuple[dict[str, Path], list[dict], list[str], pd.DataFrame]:
    """A verified tree's runs of ``task`` and ``robot``, manifests, problems and tidy rows, with each row's
    ``learner``, in today's readings: a tree made before I moved to the centroid has I at the
    chassis origin only, so its ``instability`` rows are that reading (``instability_chassis``),
    and it has no centroid I."""
    runs, ms, problems = inventory(root, task, tree, robot)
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


def md(df: pd.DataFrame, index: bool = True) -> str:
    return df.to_markdown(index=index, floatfmt=".3f")


# Markdown that every task's report writes


def problems_lines(problems: list[str]) -> list[str]:
    return [f"- {p}" for p in problems] + ([""] if problems else [])


def details(summary: str, body: list[str]) -> list[str]:
    """A folded block: one summary line in the reading part, the body for whoever opens it."""
    return ["<details>", f"<summary>{summary}</summary>", "", *body, "", "</details>", ""]


def was_drawn(drawn: Path | None, name: str) -> bool:
    """Whether this analysis drew ``name`` in its ``drawn`` folder (None: it drew none, so an image
    an earlier analysis left there is not shown)."""
    return drawn is not None and (drawn / f"{name}.png").exists()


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


@dataclass(frozen=True)
class Analysed:
    """What every task's analysis makes, and what its ``extras`` and ``report`` read."""

    task: str
    robot: str
    root: Path
    where: Path  # the part's folder: ``<out>`` for the main part, ``<out>/<task>/<robot>`` otherwise
    link: str  # that folder, from the main REPORT.md's
    drawn: Path | None  # the figures' folder, None without figures
    calibration: Path  # ``stairbench calibrate``'s files, wherever the report is written
    all_runs: dict[str, Path]  # every learner's runs of the task
    all_ms: list[dict]  # every learner's manifests
    problems: list[str]  # the runs of the grid that are missing, failed or damaged
    main: str  # the main learner
    runs: dict[str, Path]  # the main learner's runs
    ms: list[dict]  # the main learner's manifests
    df: pd.DataFrame  # the main configuration's rows
    name: str  # the main configuration
    frames: dict[str, pd.DataFrame]  # every configuration's rows, the main one's first
    learners: dict[str, str]  # each configuration's learner
    others: dict[str, tuple[str, pd.DataFrame]]  # the other learners' configurations: learner and rows
    variants: dict[str, Path] | None
    claims: pd.DataFrame  # every claim, configuration, engine and number of seeds
    grid: pd.DataFrame
    tables: dict[str, pd.DataFrame]
    evaluations: pd.DataFrame  # the main learner's final policies, evaluated
    general: pd.DataFrame
    transfer: pd.DataFrame
    lost: pd.DataFrame
    backends: list[str]
    variant_evaluations: dict[str, pd.DataFrame] = dataclasses.field(default_factory=dict)  # by variant tree


@dataclass(frozen=True)
class TaskReport:
    """A task's REPORT.md (``lines``), and its section of the main one (None for the main task,
    whose REPORT.md is the main one); ``claims``: its claims (set by :func:`analyze_task`), which
    the main report's every-robot grid reads."""

    lines: list[str]
    section: list[str] | None = None
    claims: pd.DataFrame | None = None


@dataclass(frozen=True)
class TaskAnalysis:
    """What a task's analysis declares; :func:`analyze_task` does the rest.

    ==============  ===========================================================================
    field           meaning
    ==============  ===========================================================================
    figures         ``(rows, folder) -> None``: the task's figures of the main configuration,
                    drawn in the figure worker (so a module-level function)
    claims          ``(rows, configuration) -> claims``: the claims asked of the task, at every
                    level of runs (:func:`claims_at_every_level`)
    beside_paper    whether Tables II and III are set beside the paper's (it measured ascent)
    measures        the task's own measures in generalisation.csv, beside success and R(tau)
    transfer        the transfer tables' measures, metric -> label, the success rate first
    extras          ``(analysed, worker) -> products``: the task's own tables and figures
    report          ``(analysed, products) -> TaskReport``
    ==============  ===========================================================================
    """

    figures: Callable[[pd.DataFrame, Path], Any]
    claims: Callable[[pd.DataFrame, str], pd.DataFrame]
    report: Callable[[Analysed, Any], TaskReport]
    extras: Callable[[Analysed, FigureWorker | None], Any] = lambda analysed, worker: None
    beside_paper: bool = False
    measures: tuple[str, ...] = ()
    transfer: dict[str, str] | None = None


def part_name(a: Analysed) -> str:
    return a.task if a.robot == DEFAULT_ROBOT_NAME else f"{a.task}, robot {a.robot}"


def short_section(a: Analysed) -> list[str]:
    """A part's section of the main REPORT.md where its analysis gives none: its runs, what its claims
    show at each engine's most runs, its verdict grid folded, and a link to its own report."""
    return [
        f"## {part_name(a)}",
        "",
        *problems_lines(a.problems),
        f"{len(a.ms)} completed runs of `{a.name}`; the paper's claims asked of them, at each engine's most "
        f"runs (its tables, figures and transfer: [{a.link}/REPORT.md]({a.link}/REPORT.md)):",
        "",
        *summary_lines(a.claims[a.claims.configuration == a.name]),
        "",
        *details("The verdict grid", [LEGEND + ".", "", md(a.grid, index=False)]),
    ]


def generic_report(a: Analysed, _products) -> TaskReport:
    """A task without an analysis of its own: its runs, and the paper's claims asked of it."""
    runs = f"{len(a.ms)} completed runs of `{a.name}`; the paper's claims asked of them."
    lines = [f"# stairbench report: {part_name(a)}", "", *problems_lines(a.problems), runs, "", LEGEND + "."]
    return TaskReport([*lines, "", md(a.grid, index=False), ""], short_section(a))


GENERIC = TaskAnalysis(figures=write_figures, claims=claims_at_every_level, report=generic_report)


def task_analysis(task: str) -> TaskAnalysis:
    module = get_task(task).analysis
    return importlib.import_module(module).ANALYSIS if module else GENERIC


def configurations(
    part: tuple[str, str],
    name: str,
    main: str,
    df: pd.DataFrame,
    others,
    variants: dict[str, Path] | None,
    allow_incomplete: bool,
    variant_trees: dict | None = None,
) -> tuple[dict[str, pd.DataFrame], dict[str, str], dict[str, pd.DataFrame]]:
    """Every configuration's rows of a (task, robot) part and its learner: the main one first, then
    each variant tree's that has runs of the part, then each other learner's; and each variant
    tree's final policies' evaluation rows.  ``variant_trees``: each variant's :func:`scanned`
    tree, when the caller has them already."""
    frames, learners, evaluations = {name: df}, {name: main}, {}
    for variant, path in (variants or {}).items():
        if variant in frames:
            raise ValueError(
                f"variant name {variant!r} is taken by {'the main tree' if variant == name else 'another'}"
            )
        tree = (variant_trees or {}).get(variant) or scanned(path)
        if part not in parts_in(tree):
            continue
        runs, _, _, rows = load_tree(path, allow_incomplete, part[0], tree, part[1])
        frames[variant], learners[variant] = rows.drop(columns="learner"), str(rows.learner.iloc[0])
        evaluations[variant] = load_evaluations(path, runs)
    for config, (learner, frame) in others.items():
        if config in frames:
            raise ValueError(f"configuration {config!r} of learner {learner!r} has the name of a variant tree")
        frames[config], learners[config] = frame, learner
    return frames, learners, evaluations


def analyze_task(
    root: Path,
    out: Path,
    task: str,
    tree,
    allow_incomplete: bool = False,
    variants: dict[str, Path] | None = None,
    figures: bool = True,
    calibration: Path = Path("results/calibration"),
    robot: str = DEFAULT_ROBOT_NAME,
    variant_trees: dict | None = None,
) -> TaskReport:
    """One part's (``task`` and ``robot``) tables, figures, claims, generalisation and transfer,
    under ``<out>/`` (the main part) or ``<out>/<task>/<robot>/``; returns its report, with a section
    of the main one.  Every step but the task's ``ANALYSIS`` hooks is the same for every task."""
    view = task_analysis(task)
    link = part_prefix(task, robot).rstrip("/")
    where = out / link
    all_runs, all_ms, problems, everything = load_tree(root, allow_incomplete, task, tree, robot)
    main, runs, ms, df, others = split_learners(all_runs, all_ms, everything)
    drawn = where / "figures" if figures else None
    worker = FigureWorker() if drawn else None
    if worker and drawn:  # the task's figures, on the other core while the claims are computed
        drawn.mkdir(parents=True, exist_ok=True)  # this process draws into it too, before the worker may
        worker.draw(view.figures, df, drawn)
        use_theme()
    name = configuration_of(ms)
    frames, learners, beside_evaluations = configurations(
        (task, robot), name, main, df, others, variants, allow_incomplete, variant_trees
    )
    claims = pd.concat(
        [view.claims(frame, config).assign(learner=learners[config]) for config, frame in frames.items()],
        ignore_index=True,
    ).assign(task=task)
    where.mkdir(parents=True, exist_ok=True)
    robot_spec = RobotSpec.from_config(all_ms[0]["config"]["robot"])  # the part's runs share one robot
    tables = write_tables(df, where / "tables", beside_paper=view.beside_paper, robot=robot_spec)
    claims.to_csv(where / "claims.csv", index=False)
    evaluations = load_evaluations(root, runs)
    general = generalisation(evaluations, view.measures)
    general.to_csv(where / "generalisation.csv", index=False)
    transfer, lost = write_transfer(evaluations, where / "tables", drawn, view.transfer or TRANSFER_FIGURES)
    grid = verdict_grid(claims)
    grid.to_csv(where / "tables" / "verdicts.csv", index=False)
    beside = {v: p for v, p in (variants or {}).items() if v in frames}  # the trees with runs of this part
    analysed = Analysed(
        task, robot, root, where, link, drawn, calibration, all_runs, all_ms, problems, main, runs, ms, df,
        name, frames, learners, others, beside, claims, grid, tables, evaluations, general, transfer, lost,
        sorted(df.backend.unique()), beside_evaluations,
    )  # fmt: skip
    products = view.extras(analysed, worker)
    if worker:
        worker.wait()  # the report links the figures it finds
    report = view.report(analysed, products)
    if report.section is None and (task, robot) != MAIN_PART:  # the main report's analysis, another robot
        report = TaskReport(report.lines, short_section(analysed))
    return dataclasses.replace(report, claims=claims)


def robots_of(tree, task: str) -> list[str]:
    """The robots a scanned tree has runs of ``task`` of, the default first."""
    found = {robot_of(m) for m in tree.manifests.values() if task_of(m) == task}
    return sorted(found, key=lambda r: (r != DEFAULT_ROBOT_NAME, r))


def every_robot_grid(claims: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """The verdict grid of each robot's main configuration side by side, each column naming its robot."""
    main = []
    for robot, c in claims.items():
        own = c[c.configuration == c.configuration.iloc[0]]
        main.append(own.assign(configuration=robot + " " + own.configuration))
    return verdict_grid(pd.concat(main, ignore_index=True))


def robot_agreement_lines(claims: dict[str, pd.DataFrame]) -> list[str]:
    """Which claims give the same verdicts on every robot that measures them (each robot's main
    configuration, each engine at its most runs), and which differ; each robot's verdicts are in
    the grid that follows, folded, so the list stays a few lines whatever the robots and engines."""
    verdicts: dict[str, dict[str, str]] = {}
    for robot, c in claims.items():
        own = c[c.configuration == c.configuration.iloc[0]]
        most = own[(own.seeds == own.groupby("backend").seeds.transform("max")) & own.evaluable]
        for key, g in most.groupby("claim", sort=False):
            verdicts.setdefault(key, {})[robot] = "/".join(sorted(set(g.verdict)))
    compared = {key: by_robot for key, by_robot in verdicts.items() if len(by_robot) > 1}
    same = [key for key, by_robot in compared.items() if len(set(by_robot.values())) == 1]
    differ = [key for key in compared if key not in same]
    return [listed("the same on every robot", same), listed("differs by robot", differ)]


def cross_robot_section(root: Path, out: Path, tree, task: str, claims: dict[str, pd.DataFrame]) -> list[str]:
    """A task's section of the main REPORT.md for a tree of several robots: the paper's claims
    asked of each robot side by side, and cross-robot transfer (:mod:`stairbench.analysis.robots`),
    whose tables and claims are written under ``<out>/[<task>/]cross-robot/``."""
    rows = []
    for robot in robots_of(tree, task):
        runs = {m["run"]: tree.runs[m["run"]] for m in tree.manifests.values()
                if (task_of(m), robot_of(m), learner_of(m)) == (task, robot, DEFAULT_LEARNER)}  # fmt: skip
        if runs:
            rows += [cross_robot.own_rows(load_evaluations(root, runs), robot),
                     cross_robot.other_rows(load_robot_evaluations(runs), robot)]  # fmt: skip
    links = ", ".join(f"[{r}]({part_prefix(task, r)}REPORT.md)" for r in claims if r != DEFAULT_ROBOT_NAME)
    lines = [
        f"## {task}: every robot",
        "",
        f"The paper's claims asked of each robot, at each engine's most runs; each robot's own report: {links}.",
        "",
        *robot_agreement_lines(claims),
        "",
        *details("The verdict grid of every robot", [LEGEND + ".", "", md(every_robot_grid(claims), index=False)]),
    ]
    rows = [r for r in rows if not r.empty]
    everything = pd.concat(rows, ignore_index=True) if rows else pd.DataFrame({"robot": [], "test_robot": []})
    if not (everything.test_robot != everything.robot).any():
        return [*lines, "No policy was evaluated on another robot (`stairbench evaluate RUNS --robot NAME`).", ""]
    stairs = cross_robot.per_stair(everything)
    where = out / get_task(task).path_prefix / "cross-robot"
    where.mkdir(parents=True, exist_ok=True)
    table, decided = cross_robot.table(cross_robot.per_run(stairs), task), cross_robot.claims(stairs, task)
    table.to_csv(where / "transfer.csv", index=False)
    decided.to_csv(where / "claims.csv", index=False)
    link = f"{get_task(task).path_prefix}cross-robot"
    intro = (
        "Each robot's final PPO policies on the other robots' Table I and held-out grid, in their own engine, "
        "with their training robot's bounds.  Steps to climb: the mean episode length over the staircases a run "
        "climbed, and staircase by staircase, since a policy that climbs few climbs the easy ones.  "
        f"Files: [{link}/]({link}/).  {transfer_verdicts(decided)}"
    )
    return [
        *lines,
        f"### {task}: cross-robot transfer",
        "",
        *textwrap.wrap(intro, width=105, break_on_hyphens=False),
        "",
        *details(
            "Success, R(tau) and steps to climb of each robot's policies on each robot, and the transfer claims",
            [
                cross_robot.markdown(table[table.condition == cross_robot.CONDITION]),
                *(["", md(verdict_grid(decided), index=False)] if not decided.empty else []),
            ],
        ),
    ]


def transfer_verdicts(decided: pd.DataFrame) -> str:
    """The transfer claims' verdicts, counted per reading over the claims some runs measured (a
    robot with no runs in an engine leaves its claims there unmeasured, not inconclusive)."""
    if decided.empty or not decided.evaluable.any():
        return "No robot has both sides measured."

    def counted(rows: pd.DataFrame) -> str:
        n = rows[rows.evaluable].verdict.value_counts()
        return f"{n.get('holds', 0)} of {n.sum()} measured hold, {n.get('contradicted', 0)} contradicted"

    by_staircase = decided.claim.str.endswith("-by-staircase")
    return (
        "Own policy in fewer steps, per direction, engine and staircase set: over what each run climbed, "
        f"{counted(decided[~by_staircase])}; staircase by staircase, {counted(decided[by_staircase])}."
    )


@dataclass(frozen=True)
class Written:
    """Where an analysis wrote: the main REPORT.md, and the folder of its first part (``<out>``
    for a tree with ascent runs of the default robot, else that part's ``<out>/<task>/[<robot>/]``)."""

    report: Path
    first: Path


def studies_section(tuning: Path | None) -> list[str]:
    """REPORT.md's section on the tuning studies (:mod:`stairbench.analysis.studies`), or nothing."""
    table = studies(tuning) if tuning is not None and tuning.is_dir() else pd.DataFrame()
    if table.empty:
        return []
    return [
        "## Tuning: the studies behind the tuned configurations",
        "",
        *STUDIES_INTRO,
        "",
        *details(
            f"The studies of {', '.join(table.learner)}: trials, winners, and the defaults under the same objective",
            [md(table, index=False)],
        ),
    ]


def analyze(
    root: Path,
    out: Path,
    allow_incomplete: bool = False,
    variants: dict[str, Path] | None = None,
    figures: bool = True,
    calibration: Path = Path("results/calibration"),
    tuning: Path | None = None,
) -> Written:
    """Every task's tables, figures, claims and REPORT.md from the files of ``root`` and of each
    variant tree (another PPO configuration's runs, named); steps no engine.  A task's tables and
    figures are made of the main learner's runs (PPO's); every learner's runs enter its claims,
    under their configuration's name.  Without ``figures`` (nine tenths of an analysis' time)
    every table, claim and REPORT.md is written the same, without its images.  ``calibration``:
    the folder of ``stairbench calibrate``'s files that a task's report reads (descent's fixed
    postures), wherever the report is written; ``tuning``: ``stairbench tune``'s folder, whose
    studies REPORT.md sums up (:mod:`stairbench.analysis.studies`).  Returns where it wrote
    (:class:`Written`)."""
    tree = scanned(root)
    variant_trees = {variant: scanned(path) for variant, path in (variants or {}).items()}  # once, for every part
    parts = parts_in(tree) or [MAIN_PART]  # a tree of no completed run: inventory says what it holds
    lines: list[str] = [] if parts[0] == MAIN_PART else ["# stairbench report", ""]
    claims: dict[str, dict[str, pd.DataFrame]] = {}
    robot_sections: dict[str, list[str]] = {}  # another robot's, which its task's every-robot section replaces

    def insert(section: list[str]) -> None:
        at = lines.index(MAIN_SECTION_BEFORE) if MAIN_SECTION_BEFORE in lines else len(lines)
        lines[at:at] = section

    for task, robot in parts:
        report = analyze_task(
            root, out, task, tree, allow_incomplete, variants, figures, calibration, robot, variant_trees
        )
        claims.setdefault(task, {})[robot] = report.claims
        if report.section is None:
            lines = report.lines
            continue
        (out / part_prefix(task, robot) / "REPORT.md").write_text("\n".join(report.lines) + "\n")
        if robot == DEFAULT_ROBOT_NAME:
            insert(report.section)
        else:
            robot_sections.setdefault(task, []).extend(report.section)
    for task, by_robot in claims.items():
        many = len(by_robot) > 1
        insert(cross_robot_section(root, out, tree, task, by_robot) if many else robot_sections.get(task, []))
    insert(studies_section(tuning))
    path = out / "REPORT.md"
    path.write_text("\n".join(lines) + "\n")
    return Written(path, out / part_prefix(*parts[0]))
