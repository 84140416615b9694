"""``stairbench compare NEW --baseline BASE``: final metrics of each condition and engine.

Exact when every compared run has the baseline's platform (its CPU model included: MKL picks its
kernels by CPU, and their last bits change a policy's episodes) and package versions (runs are
then bit-deterministic, so any difference in a metrics file is a regression).  Otherwise the new runs
are new draws from the same distribution at best, and each condition's mean over its new runs must
lie within the range of the baseline's runs of that condition (every seed it has), widened by a
tolerance.  The range, not a confidence interval of the baseline's mean: between disjoint seed sets
of the stored baselines (same code, same machine), the mean of three runs fell outside the 95%
interval of three other seeds ± tolerance in 9 of 144 cells, failing 5 of 6 engine-level
comparisons, and outside the range of the other seven seeds ± tolerance in none
(``tests/bench/compare_false_alarms.py``).  The price is a coarser gate than exact mode.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from stairbench.benchmark.stats import mean_ci
from stairbench.benchmark.store import DamagedRun, scan_tree

TOLERANCE = {"test_return": 0.1, "learn_return": 0.1, "instability": 0.01, "projection": 0.02}
WINDOW = 20


def final_metrics(run_dir: Path) -> dict:
    df = pd.read_csv(run_dir / "metrics.csv")
    learn, test = df[df.phase == "learn"], df[df.phase == "test"]
    last_round = test[test.episode == test.episode.max()]

    def last(metric):
        return learn[learn.metric == metric].sort_values("episode").value.tail(WINDOW).mean()

    return {
        "test_return": last_round[last_round.metric == "return"].value.mean(),
        "learn_return": last("return"),
        "instability": last("instability"),
        "projection": last("projection"),
    }


def in_range(new_values, base_values, tol: float) -> bool:
    """Tolerance mode's rule: the mean of the new runs within the baseline runs' range ± ``tol``."""
    base = np.asarray(base_values, dtype=float)
    return bool(base.min() - tol <= np.mean(new_values) <= base.max() + tol)


def seed_of(run: str) -> int:
    """``backend/condition/seedK`` -> K."""
    return int(run.rsplit("/seed", 1)[1])


def same_platform(ma: dict, mb: dict) -> bool:
    """Same machine and the same version of every package both manifests record.  A package one of
    them does not record (an engine added to PACKAGES after the baseline was made) is not compared:
    a run's metrics depend only on the packages that existed when it trained."""
    va, vb = ma.get("versions", {}), mb.get("versions", {})
    return ma.get("platform") == mb.get("platform") and all(va[k] == vb[k] for k in set(va) & set(vb))


@dataclass
class Comparison:
    """What ``compare`` found: the table, whether every metric is within its rule, and what it
    compared and what it did not."""

    table: pd.DataFrame
    ok: bool
    mode: str  # "exact" or "tolerance"
    compared: list[str]  # runs of the new tree compared with the baseline
    missing: list[str]  # baseline runs of the new tree's seeds that the new tree lacks
    unpaired: list[str]  # new runs whose seed the baseline lacks (conditions it has)
    others: int  # baseline runs of other seeds (in the ranges, in tolerance mode)
    damaged: list[str] = field(default_factory=list)  # left out under --allow-incomplete

    @property
    def missing_conditions(self) -> list[str]:
        return sorted({r.rsplit("/", 1)[0] for r in self.missing} - {r.rsplit("/", 1)[0] for r in self.compared})

    def summary(self) -> str:
        """One line: what was compared, and what was not."""
        conditions = sorted({r.rsplit("/", 1)[0] for r in self.compared})
        engines = sorted({r.split("/", 1)[0] for r in self.compared})
        line = (
            f"compared {plural(len(self.compared), 'run')} of {plural(len(conditions), 'condition')} in "
            f"{', '.join(engines)} ({self.mode} mode)"
        )
        if self.missing_conditions:
            line += (
                f"; {plural(len(self.missing_conditions), 'baseline condition')} "
                f"{'has' if len(self.missing_conditions) == 1 else 'have'} no new runs"
            )
        partly = len(self.missing) - sum(1 for r in self.missing if r.rsplit("/", 1)[0] in self.missing_conditions)
        if partly:
            line += f"; {plural(partly, 'baseline run')} of compared conditions without a new counterpart"
        if self.missing:
            line += " (--list-missing names them)"
        if self.unpaired:
            line += f"; {plural(len(self.unpaired), 'new run')} of seeds the baseline lacks, not compared"
        if self.others:
            line += (
                f"; the ranges include {plural(self.others, 'baseline run')} of other seeds"
                if self.mode == "tolerance"
                else f"; {plural(self.others, 'baseline run')} of other seeds not compared"
            )
        if self.damaged:
            line += f"; {plural(len(self.damaged), 'damaged run')} left out: " + "; ".join(self.damaged)
        return line


def plural(n: int, word: str) -> str:
    return f"{n} {word}{'' if n == 1 else 's'}"


def compare(new_root: Path, base_root: Path, allow_incomplete: bool = False) -> Comparison:
    """Every condition and metric of the new tree against the baseline.  Both trees are scanned
    and verified first (:func:`stairbench.benchmark.store.scan_tree`): a run that is not its path's
    is an error, and so is a damaged one, unless ``allow_incomplete``, which compares the rest and
    says what was left out.  A new run of a condition the baseline does not have is an error."""
    trees = scan_tree(new_root), scan_tree(base_root)
    for tree in trees:
        tree.check(allow_incomplete=True)
    damaged = trees[0].damaged + trees[1].damaged
    if damaged and not allow_incomplete:
        raise DamagedRun(
            f"{len(damaged)} damaged runs; fix or rerun them, or pass --allow-incomplete:\n  " + "\n  ".join(damaged)
        )
    new, base = trees[0].runs, trees[1].runs
    if not new:
        raise FileNotFoundError(f"no completed run under {new_root}")
    base_conditions = {r.rsplit("/", 1)[0] for r in base}
    foreign = sorted({r.rsplit("/", 1)[0] for r in new} - base_conditions)
    if foreign:
        raise ValueError(
            f"{len(foreign)} conditions of {new_root} have no run in the baseline {base_root}: "
            f"{', '.join(foreign)}; compare against a baseline that has them"
        )
    common = sorted(set(new) & set(base))
    if not common:
        raise FileNotFoundError(
            f"no completed run of {new_root} has a counterpart in {base_root} (its seeds "
            f"{sorted({seed_of(r) for r in new})} are not the baseline's)"
        )
    exact = all(same_platform(trees[0].manifests[r], trees[1].manifests[r]) for r in common)
    rows = []
    groups: dict[str, list[str]] = {}
    for r in common:
        groups.setdefault(r.rsplit("/", 1)[0], []).append(r)
    for group, runs in sorted(groups.items()):
        if exact:
            identical = all(
                pd.read_csv(new[r] / "metrics.csv").equals(pd.read_csv(base[r] / "metrics.csv")) for r in runs
            )
        reference = runs if exact else [r for r in base if r.rsplit("/", 1)[0] == group]
        finals_new = [final_metrics(new[r]) for r in runs]
        finals_base = [final_metrics(base[r]) for r in reference]
        for metric, tol in TOLERANCE.items():
            values = np.array([f[metric] for f in finals_base])
            new_values = [f[metric] for f in finals_new]
            b_mean, b_min, b_max = float(values.mean()), float(values.min()), float(values.max())
            n_mean, n_lo, n_hi = mean_ci(new_values)
            ok = identical if exact else in_range(new_values, values, tol)
            rows.append(
                {
                    "condition": group,
                    "metric": metric,
                    "runs": len(runs),
                    "baseline runs": len(reference),
                    "baseline": f"{b_mean:.3f} (range {b_min:.3f} to {b_max:.3f})",
                    "new": f"{n_mean:.3f} [{n_lo:.3f}, {n_hi:.3f}]",
                    "diff": round(n_mean - b_mean, 4),
                    "rule": "identical files" if exact else f"in range +- {tol}",
                    "ok": bool(ok),
                }
            )
    seeds = {seed_of(r) for r in new}
    table = pd.DataFrame(rows)
    return Comparison(
        table=table,
        ok=bool(table.ok.all()),
        mode="exact" if exact else "tolerance",
        compared=common,
        missing=sorted(r for r in set(base) - set(new) if seed_of(r) in seeds),
        unpaired=sorted(set(new) - set(base)),
        others=len({r for r in base if seed_of(r) not in seeds}),
        damaged=damaged,
    )
