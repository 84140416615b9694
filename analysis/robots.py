"""Cross-robot transfer: each robot's final policies on another robot, against that robot's own.

The follow-up (IEEE RAM 2021) measures it as the steps to climb: Absolem in about 47 steps with its
own default policy and about 80 with the Jaguar's; the Jaguar in about 39 with its own and about 51
with Absolem's.  Those figures are set beside the ``absolem`` and ``jaguar`` presets, built from
the authors' models; the default robot differs from their Absolem (``docs/robots.md``).

Rows: a policy on its own robot is its run's ``evaluation.csv``, in its own engine; on another robot,
its ``robots.csv`` (``stairbench evaluate RUNS --robot NAME``), where it keeps its training robot's
observation and action bounds (:class:`stairbench.benchmark.evaluation.OnAnotherRobot`).  Both are
on the test robot's own Table I and held-out grid, in the engine the policy was trained in.

The unit of replication is the run.  Each run is reduced, per test robot and staircase set, to its
success rate, its mean R(tau) (Eq. 4) and its steps to climb: the mean episode length over the
staircases it climbed (a run that climbed none has no figure, and the table says how many runs
have one).  Intervals are 95 % percentile bootstraps over runs; the claim's difference (own policy
minus the other robot's) resamples the two groups of runs apart.

A policy that climbs few staircases climbs the easy ones, which take fewer steps, so the steps to
climb of two policies that climb different staircases compare different staircases.  The claim is
therefore read twice: over every staircase each run climbed (the follow-up's measure), and
staircase by staircase: on each staircase some run of each side climbed, the mean steps of the
runs that climbed it, own minus other, averaged over those staircases (runs resampled per side).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from stairbench.analysis.claims import claim_row, decide, settled
from stairbench.analysis.tables import mean_of_finite
from stairbench.analysis.transfer import SETS, cell
from stairbench.benchmark.stats import matched_diff_ci, mean_ci, stratified_diff_ci
from stairbench.benchmark.tasks import DEFAULT_TASK

FIGURES = {"success": "success rate", "progress": "mean R(tau)", "steps": "steps to climb"}
CONDITION = "default-none"  # the follow-up compares the default reward's policies
# The follow-up's steps to climb (ascent), (test robot, policy's robot) -> steps, set beside the
# presets built from its authors' models (our default robot is not their Absolem: docs/robots.md).
FOLLOW_UP_STEPS = {
    ("absolem", "absolem"): 47,
    ("absolem", "jaguar"): 80,
    ("jaguar", "jaguar"): 39,
    ("jaguar", "absolem"): 51,
}
KEYS = ["robot", "test_robot", "backend", "reward", "noise", "seed", "set"]


def own_rows(evaluations: pd.DataFrame, robot: str) -> pd.DataFrame:
    """A robot's policies on itself, in the engine each was trained in."""
    sel = evaluations[evaluations.test_backend == evaluations.backend]
    return sel.assign(robot=robot, test_robot=robot)


def other_rows(rows: pd.DataFrame, robot: str) -> pd.DataFrame:
    """A robot's policies on other robots (``robots.csv``), in the engine each was trained in."""
    if rows.empty:
        return rows
    return rows[rows.test_backend == rows.backend].assign(robot=robot)


def per_stair(rows: pd.DataFrame) -> pd.DataFrame:
    """One row per run, test robot, staircase set and staircase: its success, R(tau) and episode
    length, and ``climbed``, the length where it climbed."""
    wide = rows[rows.metric.isin(["success", "progress", "length"])].pivot_table(
        index=[*KEYS, "stair"], columns="metric", values="value"
    )
    wide["climbed"] = wide.length.where(wide.success > 0.5)
    return wide.reset_index()


def per_run(stairs: pd.DataFrame) -> pd.DataFrame:
    """One row per run, test robot and staircase set: success rate, mean R(tau), steps to climb."""
    out = stairs.groupby(KEYS).agg(success=("success", "mean"), progress=("progress", "mean"),
                                   steps=("climbed", "mean"))  # fmt: skip
    out = out.reset_index()
    out.insert(3, "condition", out.reward + "-" + out.noise)
    return out


def steps_of_runs(stairs: pd.DataFrame) -> np.ndarray:
    """Each run's steps to climb over the staircases it climbed (runs that climbed none left out)."""
    return stairs.groupby(KEYS).climbed.mean().dropna().to_numpy()


def steps_by_staircase(stairs: pd.DataFrame, order: list[str]) -> np.ndarray:
    """(runs x staircases) of the steps where each run climbed, NaN where it did not."""
    return (
        stairs.pivot_table(index=KEYS, columns="stair", values="climbed", dropna=False)
        .reindex(columns=order)
        .to_numpy()
    )


def follow_up(task: str, test: str, robot: str) -> float:
    """The follow-up's steps to climb for the pair, where it measured them (ascent only)."""
    return FOLLOW_UP_STEPS.get((test, robot), math.nan) if task == DEFAULT_TASK else math.nan


def table(runs: pd.DataFrame, task: str) -> pd.DataFrame:
    """Per test robot, policy's robot, engine, condition and set: each figure's mean over runs with
    its interval, and the runs it is over."""
    rows = []
    for (test, robot, backend, cond, group), g in runs.groupby(["test_robot", "robot", "backend", "condition", "set"]):
        row = {"test_robot": test, "policy_robot": robot, "backend": backend, "condition": cond, "set": group,
               "runs": len(g), "runs_climbing": int(g.steps.notna().sum())}  # fmt: skip
        for figure in FIGURES:
            row[figure], row[f"{figure}_lo"], row[f"{figure}_hi"] = mean_ci(g[figure].dropna())
        row["follow_up_steps"] = follow_up(task, test, robot)
        rows.append(row)
    return pd.DataFrame(rows)


def claims(stairs: pd.DataFrame, task: str) -> pd.DataFrame:
    """Per test robot, other robot, engine and set: "the robot climbs in fewer steps with its own
    policy than with the other's", as the difference of the steps to climb (own minus other), which
    holds below 0; read over every staircase each run climbed, and staircase by staircase."""
    stairs = stairs[stairs.reward + "-" + stairs.noise == CONDITION]
    rows = []
    for (test, backend, group), g in stairs.groupby(["test_robot", "backend", "set"]):
        own, order = g[g.robot == test], sorted(set(g.stair))
        for other in sorted(set(g.robot) - {test}):
            theirs = g[g.robot == other]
            runs = min(own.seed.nunique(), theirs.seed.nunique())
            pair = (task, test, other, backend, group)
            own_steps, their_steps = steps_of_runs(own), steps_of_runs(theirs)
            climbing = min(len(own_steps), len(their_steps))
            runs_climbing = f"{len(own_steps)} and {len(their_steps)} runs climbing"
            overall = stratified_diff_ci([own_steps], [their_steps]) if climbing else None
            means = f"{mean_of_finite(own_steps):.1f} vs {mean_of_finite(their_steps):.1f} steps ({runs_climbing})"
            rows.append(decided(*pair, overall, means, runs, climbing, by_staircase=False))
            a, b = steps_by_staircase(own, order), steps_by_staircase(theirs, order)
            shared = int((np.isfinite(a).any(axis=0) & np.isfinite(b).any(axis=0)).sum())
            matched = matched_diff_ci(a, b) if shared else None
            on = f"on the {shared} of {len(order)} staircases both sides climbed ({runs_climbing})"
            rows.append(decided(*pair, matched, on, runs, climbing, by_staircase=True))
    return pd.DataFrame(rows)


@dataclass(frozen=True)
class TransferClaim:
    """The follow-up's transfer claim for one test robot, other robot and staircase set."""

    key: str
    text: str
    reading: str
    where: str = "follow-up (IEEE RAM 2021), cross-robot transfer"


def decided(task: str, test: str, other: str, backend: str, group: str, interval, measured: str, runs: int,
            climbing: int, by_staircase: bool) -> dict:  # fmt: skip
    """One claim's row, in ``claims.csv``'s columns: ``interval`` is the difference's (value, low,
    high), None where no staircase was climbed on both sides; ``measured`` says what it is over,
    of ``runs`` per side, ``climbing`` of which climbed on each."""
    region = (-math.inf, 0.0)
    claim = TransferClaim(
        key=f"own-policy-fewer-steps-{test}-vs-{other}-{group}" + ("-by-staircase" if by_staircase else ""),
        text=f"Robot {test} climbs in fewer steps with its own policy than with robot {other}'s.",
        reading=f"steps to climb{', staircase by staircase' if by_staircase else ''}, "
        f"{SETS.get(group, group)}, own minus other",
    )
    paper = [follow_up(task, test, r) for r in (test, other)]
    beside = "no follow-up figure" if math.isnan(sum(paper)) else f"follow-up: {paper[0]:g} vs {paper[1]:g} steps"
    detail = f"{measured}; {beside}"
    if interval is None:
        value = lo = hi = math.nan
        verdict, needed, would_be = "inconclusive", "", ""
        detail = f"not evaluable: no staircase climbed on both sides; {detail}"
    else:
        value, lo, hi = interval
        verdict, needed, would_be, detail = settled(
            decide(lo, hi, region), value, lo, hi, region, None, climbing, detail
        )
    row = claim_row(backend, claim, runs, (value, lo, hi), verdict, needed, would_be, interval is not None,
                    region, detail)  # fmt: skip
    return {**row, "seeds": runs, "configuration": CONDITION, "learner": "ppo", "task": task, "robot": test}


def markdown(t: pd.DataFrame) -> str:
    shown = t[["test_robot", "policy_robot", "backend", "set", "runs"]].copy()
    shown["set"] = shown.set.map(lambda s: SETS.get(s, s))
    for figure, label in FIGURES.items():
        shown[label] = [cell(*v) if np.isfinite(v[0]) else "none climbed"
                        for v in zip(t[figure], t[f"{figure}_lo"], t[f"{figure}_hi"])]  # fmt: skip
    shown["runs climbing"] = t.runs_climbing
    shown["follow-up steps"] = t.follow_up_steps.map(lambda v: "" if math.isnan(v) else f"{v:g}")
    return shown.to_markdown(index=False)
