"""Every claim of the paper that has a number or a direction, evaluated per engine.

Each claim is a function of one engine's tidy rows returning (measured, low, high, holds, detail).
Units of resampling: learning-episode values are pooled over the three seeds (the last or first
``WINDOW`` episodes of each); convergence episodes are per seed (three values, so their interval is
coarse); test values pool the three staircases of the last test round of each seed.  A claim of a
direction holds when the 95% interval of the difference excludes zero on the claimed side; a claim
of no difference holds when the interval contains zero.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import pandas as pd

from analysis.curves import EMA_LEARN, condition_rows, ema, per_seed
from analysis.stats import diff_ci, mean_ci

WINDOW = 20


@dataclass(frozen=True)
class Claim:
    key: str
    text: str
    where: str
    evaluate: Callable[[pd.DataFrame, str], tuple]


def learn_values(df, backend, reward, noise, metric, which="last"):
    out = []
    for s in per_seed(condition_rows(df, backend, reward, noise), "learn", metric).values():
        out.extend((s.values[-WINDOW:] if which == "last" else s.values[:WINDOW]).tolist())
    return out


def final_test_values(df, backend, reward, noise, metric):
    rows = condition_rows(df, backend, reward, noise)
    rows = rows[(rows.phase == "test") & (rows.metric == metric)]
    last = rows.groupby("seed").episode.transform("max")
    return rows[rows.episode == last].value.tolist()


def convergence_episodes(df, backend, reward, noise):
    """Per seed: the episode from which the EMA-smoothed return stays at or above 95% of its final
    level (the mean of the last WINDOW episodes); a lucky first success does not count."""
    out = []
    for s in per_seed(condition_rows(df, backend, reward, noise), "learn", "return").values():
        smooth = ema(s.values, EMA_LEARN)
        below = np.flatnonzero(smooth < 0.95 * np.mean(s.values[-WINDOW:]))
        out.append(int(below[-1]) + 1 if len(below) else 0)
    return out


def c_convergence(df, b):
    eps = sum((convergence_episodes(df, b, r, "none") for r in ("default", "nesm", "sp")), [])
    m, lo, hi = mean_ci(eps)
    return m, lo, hi, lo <= 200 and hi >= 150, f"episodes per seed {eps}; paper: ~175 (converged by 200)"


def c_rise(df, b):
    first = mean_ci(learn_values(df, b, "default", "none", "return", "first"))
    last = mean_ci(learn_values(df, b, "default", "none", "return", "last"))
    holds = first[1] <= 0.6 and first[2] >= 0.4 and last[1] >= 0.9
    return last[0], last[1], last[2], holds, (f"first {WINDOW} episodes {first[0]:.2f} [{first[1]:.2f}, "
                                              f"{first[2]:.2f}] -> last {WINDOW}; paper: ~0.5 -> ~1")


def c_safety_costs_return(df, b):
    d = diff_ci(learn_values(df, b, "default", "none", "return"),
                learn_values(df, b, "nesm", "none", "return") + learn_values(df, b, "sp", "none", "return"))
    return (*d, d[1] > 0, "final return default minus NESM/SP (pooled); paper: safety rewards slightly lower")


def c_test_improves(df, b):
    rows = condition_rows(df, b, "default", "none")
    rows = rows[(rows.phase == "test") & (rows.metric == "return")]
    first = rows[rows.episode == 0].value
    last = rows[rows.episode == rows.groupby("seed").episode.transform("max")].value
    d = diff_ci(last, first)
    return (*d, d[1] > 0, "last minus first test return (default); paper: test reward rises during learning")


def c_instability_rises(df, b):
    late, early = [], []
    for r in ("default", "nesm", "sp"):
        for s in per_seed(condition_rows(df, b, r, "none"), "learn", "instability").values():
            early.extend(s.values[:100].tolist())
            late.extend(s.values[100:].tolist())
    d = diff_ci(late, early) if late else (float("nan"),) * 3
    return (*d, bool(late) and d[1] > 0, "mean I after minus before episode 100; paper: I rises after 100")


def sp_minus_others(df, b, values, metric):
    """SP's values minus the pooled default and NESM values of the same kind."""
    others = values(df, b, "default", "none", metric) + values(df, b, "nesm", "none", metric)
    return diff_ci(values(df, b, "sp", "none", metric), others)


def c_sp_least_stable(df, b):
    d = sp_minus_others(df, b, learn_values, "instability")
    return (*d, d[1] > 0, "final I of SP minus default/NESM; paper: SP has the highest instability at the end")


def c_nesm_not_safer(df, b):
    d = diff_ci(learn_values(df, b, "nesm", "none", "instability"),
                learn_values(df, b, "default", "none", "instability"))
    return (*d, d[2] >= 0, "final I of NESM minus default; paper: NESM no safer than default (not different)")


def c_sp_most_traction(df, b):
    d = sp_minus_others(df, b, learn_values, "projection")
    return (*d, d[1] > 0, "final P/P_max of SP minus default/NESM (learning); paper: SP keeps the highest")


def c_sp_most_traction_test(df, b):
    d = sp_minus_others(df, b, final_test_values, "projection")
    return (*d, d[1] > 0, "final-round test P/P_max of SP minus default/NESM; paper: SP highest in tests")


def c_high_noise_slower(df, b):
    high, none = convergence_episodes(df, b, "default", "high"), convergence_episodes(df, b, "default", "none")
    d = diff_ci(high, none)
    return (*d, d[1] > 0, f"convergence episode high minus none, per seed {high} vs {none}")


def c_high_noise_same_final(df, b):
    d = diff_ci(learn_values(df, b, "default", "high", "return"), learn_values(df, b, "default", "none", "return"))
    return (*d, d[1] <= 0 <= d[2] or abs(d[0]) < 0.05,
            "final learning return high minus none; paper: the same return after 250 episodes")


def c_low_medium_converge_alike(df, b):
    none = convergence_episodes(df, b, "default", "none")
    other = convergence_episodes(df, b, "default", "low") + convergence_episodes(df, b, "default", "medium")
    d = diff_ci(other, none)
    return (*d, d[1] <= 0 <= d[2], "convergence episode low/medium minus none; paper: they converge alike")


def c_high_noise_hurts_tests(df, b):
    d = diff_ci(final_test_values(df, b, "default", "high", "return"),
                final_test_values(df, b, "default", "none", "return"))
    return (*d, d[2] < 0, "final test return high minus none; paper: high noise lowers the test reward")


def c_noise_keeps_safety(df, b):
    worst, detail = 0.0, []
    for phase in ("learn", "test"):
        sel = df[(df.backend == b) & (df.reward == "default") & (df.phase == phase)]
        for metric in ("instability", "projection"):
            base = sel[(sel.noise == "none") & (sel.metric == metric)].value
            for noise in ("low", "medium", "high"):
                v = sel[(sel.noise == noise) & (sel.metric == metric)].value
                if len(v) and len(base):
                    ratio = abs(v.mean() - base.mean()) / max(base.std(), 1e-9)
                    worst = max(worst, ratio)
                    detail.append(f"{phase}/{metric}/{noise} {ratio:.2f}")
    return worst, worst, worst, worst <= 1.0, ("largest |mean - mean_none| / std_none over Tables II/III; "
                                                "holds if <= 1; " + ", ".join(detail))


CLAIMS = [
    Claim("convergence-175", "Policies converge around 175 episodes (default, NESM, SP)", "IV-A, Fig. 5a",
          c_convergence),
    Claim("return-0.5-to-1", "Mean learning return rises from about 0.5 to about 1", "IV-A, Fig. 5a", c_rise),
    Claim("safety-lowers-return", "Safety rewards reach slightly lower returns than the default", "IV-A",
          c_safety_costs_return),
    Claim("test-return-rises", "Test return rises during learning", "IV-A, Fig. 5b", c_test_improves),
    Claim("instability-rises-after-100", "Instability rises after episode 100", "IV-A, Fig. 6a",
          c_instability_rises),
    Claim("sp-least-stable", "By the end, SP has the highest instability", "IV-A, Fig. 6", c_sp_least_stable),
    Claim("nesm-not-safer", "NESM's instability is no lower than the default's", "IV-A, V", c_nesm_not_safer),
    Claim("sp-highest-projection", "SP keeps the highest P/P_max during learning", "IV-A, Fig. 7a",
          c_sp_most_traction),
    Claim("sp-highest-projection-test", "SP keeps the highest P/P_max in tests", "IV-A, Fig. 7b",
          c_sp_most_traction_test),
    Claim("high-noise-slower", "High noise slows convergence", "IV-B, Fig. 8a", c_high_noise_slower),
    Claim("high-noise-same-final", "High noise reaches the same final return", "IV-B, Fig. 8a",
          c_high_noise_same_final),
    Claim("low-medium-noise-alike", "Low and medium noise converge like no noise", "IV-B, Fig. 8a",
          c_low_medium_converge_alike),
    Claim("high-noise-hurts-tests", "High noise lowers the final test return", "IV-B, Fig. 8b",
          c_high_noise_hurts_tests),
    Claim("noise-keeps-safety", "Noise leaves I and P/P_max within the spreads of Tables II/III", "IV-B, Tables II-III",
          c_noise_keeps_safety),
]


def evaluate_claims(df: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for backend in sorted(df.backend.unique()):
        sub = df[df.backend == backend]
        for claim in CLAIMS:
            try:
                value, lo, hi, holds, detail = claim.evaluate(sub, backend)
            except (ValueError, KeyError, IndexError) as err:
                value = lo = hi = float("nan")
                holds, detail = False, f"not evaluable on these results: {err}"
            rows.append({"backend": backend, "claim": claim.key, "text": claim.text, "where": claim.where,
                         "value": value, "ci_low": lo, "ci_high": hi, "holds": bool(holds), "detail": detail})
    return pd.DataFrame(rows)
