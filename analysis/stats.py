"""Bootstrap intervals (scipy.stats.bootstrap, percentile, 95%), seeded so reports are reproducible."""

from __future__ import annotations

import numpy as np
from scipy.stats import bootstrap

RESAMPLES = 2000


def mean_ci(values) -> tuple[float, float, float]:
    """(mean, low, high) of the mean; with fewer than two distinct values the interval is the mean."""
    v = np.asarray(values, dtype=float)
    if len(v) == 0:
        return (float("nan"),) * 3
    m = float(v.mean())
    if len(np.unique(v)) < 2:
        return m, m, m
    res = bootstrap((v,), np.mean, confidence_level=0.95, n_resamples=RESAMPLES, method="percentile",
                    random_state=np.random.default_rng(0))
    return m, float(res.confidence_interval.low), float(res.confidence_interval.high)


def diff_ci(a, b) -> tuple[float, float, float]:
    """(mean(a) - mean(b), low, high), resampling the two groups independently."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    d = float(a.mean() - b.mean())
    if len(np.unique(np.concatenate([a, b]))) < 2 or len(a) < 2 or len(b) < 2:
        return d, d, d
    res = bootstrap((a, b), lambda x, y, axis=-1: np.mean(x, axis=axis) - np.mean(y, axis=axis),
                    confidence_level=0.95, n_resamples=RESAMPLES, method="percentile",
                    random_state=np.random.default_rng(0))
    return d, float(res.confidence_interval.low), float(res.confidence_interval.high)
