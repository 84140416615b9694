"""Run-level statistics as rliable does them: the run (seed) is the unit of replication.

Every function takes per-run values, one number per run, grouped in strata (one stratum per
condition).  Intervals are 95% percentile bootstraps (scipy.stats.bootstrap) that resample runs
within each stratum independently (rliable's stratified bootstrap), seeded so that a report is
reproducible.  Episodes of one run are never treated as independent samples: they share one
policy's trajectory.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from scipy.stats import bootstrap, trim_mean

RESAMPLES = 2000
CONFIDENCE = 0.95


def _interval(samples: list[np.ndarray], statistic) -> tuple[float, float, float]:
    """(statistic, low, high); a point interval when resampling cannot change the statistic, and
    not a number when a stratum has no run (a tree analysed with ``--allow-incomplete``)."""
    samples = [np.asarray(s, dtype=float) for s in samples]
    if any(len(s) == 0 for s in samples):
        return (float("nan"),) * 3
    value = float(statistic(*samples))
    if any(len(s) < 2 for s in samples) or len(np.unique(np.concatenate(samples))) < 2:
        return value, value, value
    res = bootstrap(
        samples,
        lambda *xs, axis=-1: statistic(*xs, axis=axis),
        confidence_level=CONFIDENCE,
        n_resamples=RESAMPLES,
        method="percentile",
        random_state=np.random.default_rng(0),
    )
    return value, float(res.confidence_interval.low), float(res.confidence_interval.high)


def mean_ci(values) -> tuple[float, float, float]:
    """(mean, low, high) of one group of per-run values."""
    v = np.asarray(values, dtype=float)
    if len(v) == 0:
        return (float("nan"),) * 3
    return _interval([v], lambda x, axis=-1: np.mean(x, axis=axis))


def stratified_mean_ci(strata: list) -> tuple[float, float, float]:
    """Mean over strata of each stratum's mean, resampling runs within each stratum."""
    n = len(strata)
    return _interval(list(strata), lambda *xs, axis=-1: sum(np.mean(x, axis=axis) for x in xs) / n)


def stratified_statistic_ci(strata: list, statistic) -> tuple[float, float, float]:
    """Any statistic of the strata's per-run values (``statistic(*strata, axis=-1)``), each stratum
    resampled on its own."""
    return _interval(list(strata), statistic)


def stratified_diff_ci(a: list, b: list) -> tuple[float, float, float]:
    """(mean over a's strata) - (mean over b's strata) of per-run values, each stratum resampled
    on its own: the difference between two sets of conditions with the run as the unit."""
    na, nb = len(a), len(b)

    def diff(*xs, axis=-1):
        return sum(np.mean(x, axis=axis) for x in xs[:na]) / na - sum(np.mean(x, axis=axis) for x in xs[na:]) / nb

    return _interval(list(a) + list(b), diff)


def matched_diff_ci(a, b) -> tuple[float, float, float]:
    """Staircase by staircase, a's mean minus b's, averaged over the staircases both have a value
    on: ``a`` and ``b`` are (runs x staircases) arrays, NaN where a run has none.  The runs of each
    side are resampled apart (the run stays the unit); a resample's staircase with no value on a
    side drops out of that resample."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)

    def statistic(x, y):
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN staircases drop out
            return np.nanmean(np.nanmean(x, axis=-2) - np.nanmean(y, axis=-2), axis=-1)

    if len(a) == 0 or len(b) == 0 or not np.isfinite(statistic(a, b)):
        return (float("nan"),) * 3
    value = float(statistic(a, b))
    rng = np.random.default_rng(0)
    ia, ib = (rng.integers(0, len(x), size=(RESAMPLES, len(x))) for x in (a, b))
    draws = statistic(a[ia], b[ib])
    low, high = np.nanpercentile(draws, [50 * (1 - CONFIDENCE), 50 * (1 + CONFIDENCE)])
    return value, float(low), float(high)


def iqm(values, axis=-1):
    """Interquartile mean (rliable's IQM): the mean of the middle 50% of runs."""
    return trim_mean(values, 0.25, axis=axis)


def iqm_ci(values) -> tuple[float, float, float]:
    return _interval([np.asarray(values, dtype=float)], iqm)


def probability_of_improvement(x, y) -> tuple[float, float, float]:
    """P(X > Y) for a run of X against a run of Y (ties count half), with its bootstrap interval."""

    def poi(a, b, axis=-1):
        a, b = np.moveaxis(a, axis, -1), np.moveaxis(b, axis, -1)
        greater = (a[..., :, None] > b[..., None, :]).mean(axis=(-2, -1))
        ties = (a[..., :, None] == b[..., None, :]).mean(axis=(-2, -1))
        return greater + 0.5 * ties

    return _interval([np.asarray(x, dtype=float), np.asarray(y, dtype=float)], poi)


def wilson(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """The 95% Wilson score interval of a rate of ``successes`` in ``n``."""
    if n == 0:
        return math.nan, math.nan
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)
