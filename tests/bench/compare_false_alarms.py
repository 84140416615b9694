"""How often `stairbench compare`'s tolerance rule fails runs that differ only by their seeds.

Between disjoint seed sets of one stored tree (the same code on the same machine), every failed
cell is a false alarm.  Three of the seeds play the new runs and the other seven the baseline, for
each of the sets {0, 1, 2}, {3, 4, 5}, {6, 7, 8}, in every engine with 10 seeds; the rule is
judged beside the one it replaced (the new mean within the baseline's 95% bootstrap interval of
the same number of seeds ± the tolerance).  Run from the repository root:

    .venv/bin/python tests/bench/compare_false_alarms.py [results/baselines]
"""

import sys
from pathlib import Path

import numpy as np

from stairbench.analysis.compare import TOLERANCE, final_metrics, in_range
from stairbench.benchmark.stats import mean_ci

SETS = [(0, 1, 2), (3, 4, 5), (6, 7, 8)]


def main(root: Path) -> None:
    finals = {}
    for manifest in sorted(root.glob("*/*/seed*/manifest.json")):
        run = manifest.parent
        finals[(run.parts[-3], run.parts[-2], int(run.name.removeprefix("seed")))] = final_metrics(run)
    groups = sorted({key[:2] for key in finals if all((*key[:2], s) in finals for s in range(10))})
    engines = sorted({g[0] for g in groups})
    cells = {"range of the other seven ± tolerance": 0, "95% interval of three other seeds ± tolerance": 0}
    comparisons = dict.fromkeys(cells, 0)
    n_cells = n_comparisons = 0
    for new_seeds in SETS:
        rest = [s for s in range(10) if s not in new_seeds]
        others = next(s for s in SETS if s != new_seeds)
        for engine in engines:
            failed = dict.fromkeys(cells, False)
            for group in (g for g in groups if g[0] == engine):
                for metric, tol in TOLERANCE.items():
                    new = [finals[(*group, s)][metric] for s in new_seeds]
                    _, lo, hi = mean_ci([finals[(*group, s)][metric] for s in others])
                    outcomes = (
                        not in_range(new, [finals[(*group, s)][metric] for s in rest], tol),
                        not lo - tol <= np.mean(new) <= hi + tol,
                    )
                    for rule, out in zip(cells, outcomes):
                        cells[rule] += out
                        failed[rule] |= out
                    n_cells += 1
            n_comparisons += 1
            for rule in cells:
                comparisons[rule] += failed[rule]
    for rule in cells:
        print(
            f"{rule}: {cells[rule]} of {n_cells} cells, {comparisons[rule]} of {n_comparisons} "
            f"engine-level comparisons fail"
        )


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "results/baselines"))
