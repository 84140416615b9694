"""The tuning studies behind the tuned configurations (``stairbench tune``), one row per learner.

Per study: the trials it counted (completed or pruned; the declared budget is 20), those cut short
or diverged, the wall-clock hours of all its trials (those cut short included), its winner and the
winner's score, and beside it the learner's default configuration scored by the same objective
(``stairbench tune --reference``: the same two training seeds, steps and tuning staircases).

A winner's score is the largest of the study's trial scores, each the mean of two training seeds,
so it is biased upward: the winner's curse.  The reference is one configuration, not selected.
Neither is a result of the comparison; the tuned configuration's baselines (fresh seeds, Table I
and the held-out grid) in the learner table are.  With two seeds a score has no interval worth the
name, so each seed's score is shown beside the mean.

The folder is read as received from elsewhere: only ``<learner>/trials.csv`` and
``<learner>/reference.json`` of the learners ``stairbench tune`` has spaces for, each a regular file
(no symbolic link is followed, nor a linked learner folder), within a bound, parsed, never run.
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import pandas as pd

from stairbench.benchmark.store import read_bounded
from stairbench.benchmark.tune import SPACES

TRIALS_BYTES = 1 << 20  # a 20-trial study's trials.csv is 4 kB
REFERENCE_BYTES = 64 << 10
COUNTED = ("COMPLETE", "PRUNED")
INTRO = [
    "Each learner's study under one declared budget (`docs/tuning-declaration.md`): a trial's score is its",
    "final deterministic policy's mean R(tau) on tuning staircases 0-19, over 2 training seeds (the seeds",
    "90000 and 90001, the unit of replication; each seed's score beside the mean). The winner's score is the",
    "largest of the trials', so it overstates its configuration; the defaults, scored the same way and not",
    "selected, are what it is set beside. The tuned baselines in the learner table are the comparison.",
]


def seed_scores(trial: pd.Series) -> list[float]:
    """Each training seed's score of a trial, from its running means (``intermediate_values_k``)."""
    means = [trial[c] for c in sorted(trial.index) if c.startswith("intermediate_values_") and pd.notna(trial[c])]
    return [(k + 1) * m - k * prev for k, (m, prev) in enumerate(zip(means, [0.0, *means]))]


def scores_text(mean: float, seeds: list[float]) -> str:
    return f"{mean:.3f} (n={len(seeds)}: {', '.join(f'{s:.3f}' for s in seeds)})"


def study_row(folder: Path, learner: str) -> dict | None:
    """The row of one learner's study, or None if the folder holds none."""
    if folder.is_symlink() or not (folder / "trials.csv").exists():
        return None
    trials = pd.read_csv(io.BytesIO(read_bounded(folder / "trials.csv", TRIALS_BYTES)))
    if not {"number", "state", "value", "duration"} <= set(trials.columns):
        raise ValueError(
            f"{folder / 'trials.csv'} is not a study's trials (stairbench tune writes number, state, value, duration)"
        )
    complete = trials[trials.state == "COMPLETE"]
    # an empty column reads back as floats (all NaN), a filled one as strings
    diverged = int(trials.diverged.dropna().astype(str).str.strip().ne("").sum()) if "diverged" in trials else 0
    row = {
        "learner": learner,
        "trials counted": int(trials.state.isin(COUNTED).sum()),
        "completed": len(complete),
        "cut short or failed": int((trials.state == "FAIL").sum()),
        "diverged (pruned)": int(diverged),
        "hours of trials (wall)": pd.to_timedelta(trials.duration).sum().total_seconds() / 3600,
        "winner": "–",
        "winner's score": "–",
    }
    if len(complete):
        best = complete.loc[complete.value.idxmax()]
        row["winner"] = f"trial {int(best.number)}"
        row["winner's score"] = scores_text(best.value, seed_scores(best))
    row["defaults, as a trial"] = row["winner minus defaults"] = "–"
    if (folder / "reference.json").exists():
        ref = json.loads(read_bounded(folder / "reference.json", REFERENCE_BYTES))
        scores = [float(s) for s in ref["scores"]]
        row["defaults, as a trial"] = f"`{ref['config_name']}` " + scores_text(float(ref["score"]), scores)
        if len(complete):
            row["winner minus defaults"] = f"{best.value - float(ref['score']):+.3f}"
    return row


def studies(tuning: Path) -> pd.DataFrame:
    """One row per learner whose study ``tuning`` holds, in ``stairbench tune``'s order."""
    rows = [row for learner in SPACES if (row := study_row(tuning / learner, learner)) is not None]
    return pd.DataFrame(rows)
