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

from pathlib import Path

import numpy as np
import pandas as pd

from stairbench.benchmark.stats import mean_ci
from stairbench.benchmark.store import DamagedRun, read_manifest, verify_run

TOLERANCE = {"test_return": 0.1, "learn_return": 0.1, "instability": 0.01, "projection": 0.02}
WINDOW = 20


def final_metrics(run_dir: Path) -> dict:
    df = pd.read_csv(run_dir / "metrics.csv")
    learn, test = df[df.phase == "learn"], df[df.phase == "test"]
    last_round = test[test.episode == test.episode.max()]

    def last(metric):
        return learn[learn.metric == metric].sort_values("episode").value.tail(WINDOW).mean()

    return {"test_return": last_round[last_round.metric == "return"].value.mean(), "learn_return": last("return"),
            "instability": last("instability"), "projection": last("projection")}


def in_range(new_values, base_values, tol: float) -> bool:
    """Tolerance mode's rule: the mean of the new runs within the baseline runs' range ± ``tol``."""
    base = np.asarray(base_values, dtype=float)
    return bool(base.min() - tol <= np.mean(new_values) <= base.max() + tol)


def seed_of(run: str) -> int:
    """``backend/condition/seedK`` -> K."""
    return int(run.rsplit("/seed", 1)[1])


def same_platform(a: Path, b: Path) -> bool:
    """Same machine and the same version of every package both manifests record.  A package one of
    them does not record (an engine added to PACKAGES after the baseline was made) is not compared:
    a run's metrics depend only on the packages that existed when it trained."""
    ma, mb = read_manifest(a), read_manifest(b)
    va, vb = ma.get("versions", {}), mb.get("versions", {})
    return ma.get("platform") == mb.get("platform") and all(va[k] == vb[k] for k in set(va) & set(vb))


def verified_runs(root: Path) -> tuple[dict[str, Path], list[str]]:
    """Every completed run under ``root`` whose files match its manifest, and one line for each run
    directory that fails verification (an unreadable manifest, a file missing, truncated or altered)."""
    runs, damaged = {}, []
    for path in sorted(Path(root).rglob("manifest.json")):
        try:
            manifest = verify_run(path.parent)
        except DamagedRun as err:
            damaged.append(str(err))
            continue
        if manifest.get("status") == "completed":
            runs[manifest["run"]] = path.parent
    return runs, damaged


def compare(new_root: Path, base_root: Path, allow_incomplete: bool = False) -> tuple[pd.DataFrame, bool, str, list[str]]:
    """The comparison table, whether every metric is within its rule, a note on the mode, and the
    baseline runs that have no new counterpart.  Every run of both trees is verified first: a
    damaged one is an error that names it, unless ``allow_incomplete``, which compares the rest and
    says what was left out."""
    (new, damaged_new), (base, damaged_base) = verified_runs(new_root), verified_runs(base_root)
    damaged = damaged_new + damaged_base
    if damaged and not allow_incomplete:
        raise DamagedRun(f"{len(damaged)} damaged runs; fix or rerun them, or pass --allow-incomplete:\n  "
                         + "\n  ".join(damaged))
    common = sorted(set(new) & set(base))
    if not common:
        raise FileNotFoundError(f"no completed run of {new_root} has a counterpart in {base_root}")
    exact = all(same_platform(new[r], base[r]) for r in common)
    rows = []
    groups: dict[str, list[str]] = {}
    for r in common:
        groups.setdefault(r.rsplit("/", 1)[0], []).append(r)
    for group, runs in sorted(groups.items()):
        if exact:
            identical = all(pd.read_csv(new[r] / "metrics.csv").equals(pd.read_csv(base[r] / "metrics.csv"))
                            for r in runs)
        reference = runs if exact else [r for r in base if r.rsplit("/", 1)[0] == group]
        finals_new = [final_metrics(new[r]) for r in runs]
        finals_base = [final_metrics(base[r]) for r in reference]
        for metric, tol in TOLERANCE.items():
            values = np.array([f[metric] for f in finals_base])
            new_values = [f[metric] for f in finals_new]
            b_mean, b_min, b_max = float(values.mean()), float(values.min()), float(values.max())
            n_mean, n_lo, n_hi = mean_ci(new_values)
            ok = identical if exact else in_range(new_values, values, tol)
            rows.append({"condition": group, "metric": metric, "runs": len(runs), "baseline runs": len(reference),
                         "baseline": f"{b_mean:.3f} (range {b_min:.3f} to {b_max:.3f})",
                         "new": f"{n_mean:.3f} [{n_lo:.3f}, {n_hi:.3f}]", "diff": round(n_mean - b_mean, 4),
                         "rule": "identical files" if exact else f"in range +- {tol}", "ok": bool(ok)})
    seeds = {seed_of(r) for r in new}
    missing = sorted(r for r in set(base) - set(new) if seed_of(r) in seeds)
    note = f"{len(common)} runs compared ({'exact' if exact else 'tolerance'} mode)"
    if damaged:
        note += f"; {len(damaged)} damaged runs left out: " + "; ".join(damaged)
    if missing:
        note += f"; {len(missing)} baseline runs of these seeds have no new counterpart (listed below)"
    others = len({r for r in base if seed_of(r) not in seeds})
    if others:
        note += (f"; {others} baseline runs of other seeds not compared" if exact else
                 f"; the ranges include {others} baseline runs of other seeds")
    table = pd.DataFrame(rows)
    return table, bool(table.ok.all()), note, missing
