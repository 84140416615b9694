"""Every claim of the paper that has a number or a direction, evaluated per engine, run by run.

Each claim reduces every run to one number (its docstring says which), then compares conditions
with a stratified bootstrap over runs (:mod:`analysis.stats`): the run is the unit of replication,
as in rliable; episodes of one run are never pooled as independent samples.  The verdict is one of
three words:

* ``holds``: the 95% interval lies where the claim says (beyond zero on the claimed side; inside the
  equivalence margin; inside the band around the paper's value);
* ``contradicted``: the interval lies wholly where the claim says it should not (beyond zero on the
  other side; wholly outside the margin or band);
* ``inconclusive``: otherwise.  With three runs per condition many claims end here; that is what
  three runs can show.

Margins and bands are declared next to their claims, each with its reason.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import pandas as pd

from analysis.curves import EMA_LEARN, ema, per_seed
from analysis.stats import stratified_diff_ci, stratified_mean_ci

WINDOW = 20
INF = float("inf")
POSITIVE, NEGATIVE = (0.0, INF), (-INF, 0.0)  # where a directional claim holds
VERDICTS = ("holds", "contradicted", "inconclusive")
REWARDS = ("default", "nesm", "sp")


# ---- the three verdicts ------------------------------------------------------------------------
def directional(lo: float, hi: float, sign: int) -> str:
    """A claimed sign of a difference: +1 (positive) or -1 (negative)."""
    if (lo > 0 and sign > 0) or (hi < 0 and sign < 0):
        return "holds"
    if (hi < 0 and sign > 0) or (lo > 0 and sign < 0):
        return "contradicted"
    return "inconclusive"


def within(lo: float, hi: float, low: float, high: float) -> str:
    """A claimed value or equivalence: the interval inside [low, high] holds, wholly outside contradicts."""
    if low <= lo and hi <= high:
        return "holds"
    if hi < low or lo > high:
        return "contradicted"
    return "inconclusive"


def at_least(lo: float, hi: float, bound: float) -> str:
    if lo >= bound:
        return "holds"
    if hi < bound:
        return "contradicted"
    return "inconclusive"


def slightly(lo: float, hi: float, sign: int, bound: float) -> str:
    """A small difference of a claimed sign: beyond zero on that side, and smaller than ``bound``."""
    a, b = (lo, hi) if sign > 0 else (-hi, -lo)
    if a > 0 and b < bound:
        return "holds"
    if b < 0 or a > bound:
        return "contradicted"
    return "inconclusive"


def combined(*verdicts: str) -> str:
    if "contradicted" in verdicts:
        return "contradicted"
    return "holds" if all(v == "holds" for v in verdicts) else "inconclusive"


# ---- per-run statistics ------------------------------------------------------------------------
def rows_of(df: pd.DataFrame, reward: str, noise: str) -> pd.DataFrame:
    return df[(df.reward == reward) & (df.noise == noise)]


def learn_window(df, reward, noise, metric, which="last") -> np.ndarray:
    """Per run: the mean of its last (or first) WINDOW learning episodes."""
    series = per_seed(rows_of(df, reward, noise), "learn", metric).values()
    return np.array([(s.values[-WINDOW:] if which == "last" else s.values[:WINDOW]).mean() for s in series])


def final_test(df, reward, noise, metric) -> np.ndarray:
    """Per run: the mean over the Table I staircases of its last test round."""
    rows = rows_of(df, reward, noise)
    rows = rows[(rows.phase == "test") & (rows.metric == metric)]
    last = rows[rows.episode == rows.groupby("seed").episode.transform("max")]
    return last.groupby("seed").value.mean().values


def test_gain(df, reward, noise) -> np.ndarray:
    """Per run: its last test round's mean return minus its first round's."""
    rows = rows_of(df, reward, noise)
    rows = rows[(rows.phase == "test") & (rows.metric == "return")]
    by_round = rows.groupby(["seed", "episode"]).value.mean()
    return np.array([g.iloc[-1] - g.iloc[0] for _, g in by_round.groupby(level="seed")])


def convergence(df, reward, noise) -> np.ndarray:
    """Per run: the episode from which its EMA-smoothed return stays at or above 95% of its final
    level (the mean of its last WINDOW episodes); a lucky first success does not count."""
    out = []
    for s in per_seed(rows_of(df, reward, noise), "learn", "return").values():
        smooth = ema(s.values, EMA_LEARN)
        below = np.flatnonzero(smooth < 0.95 * np.mean(s.values[-WINDOW:]))
        out.append(int(below[-1]) + 1 if len(below) else 0)
    return np.array(out, dtype=float)


def instability_rise(df, reward, noise) -> np.ndarray:
    """Per run: its mean I after learning episode 100 minus its mean I before."""
    series = per_seed(rows_of(df, reward, noise), "learn", "instability").values()
    return np.array([s.values[100:].mean() - s.values[:100].mean() for s in series if len(s) > 100])


def run_mean(df, reward, noise, phase, metric) -> np.ndarray:
    """Per run: the mean of a metric over all its episodes of one phase (Tables II and III)."""
    rows = rows_of(df, reward, noise)
    rows = rows[(rows.phase == phase) & (rows.metric == metric)]
    return rows.groupby("seed").value.mean().values


# ---- the claims ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Claim:
    key: str
    text: str
    where: str
    evaluate: Callable[[pd.DataFrame], tuple]  # -> (value, low, high, verdict, detail, (region low, high))


def c_convergence(df):
    """Per run: its convergence episode; the mean over the three rewards (strata) must lie in the
    band 175 +- 25 episodes: the paper says "around 175" and "by 200 episodes ... converge"."""
    m, lo, hi = stratified_mean_ci([convergence(df, r, "none") for r in REWARDS])
    return m, lo, hi, within(lo, hi, 150, 200), "band [150, 200] episodes; paper: ~175 (converged by 200)", (150, 200)


def c_rise(df):
    """Per run: the mean of its first and of its last 20 learning episodes (default reward).  The
    first must lie in 0.5 +- 0.1 (the paper's "0.5 at the beginning", read off a smoothed curve),
    the last at or above 0.9 ("up to 1")."""
    first = stratified_mean_ci([learn_window(df, "default", "none", "return", "first")])
    last = stratified_mean_ci([learn_window(df, "default", "none", "return", "last")])
    verdict = combined(within(first[1], first[2], 0.4, 0.6), at_least(last[1], last[2], 0.9))
    return last[0], last[1], last[2], verdict, (f"last {WINDOW} episodes >= 0.9, and first {WINDOW} "
                                                f"{first[0]:.2f} [{first[1]:.2f}, {first[2]:.2f}] in [0.4, 0.6]"), (0.9, INF)


SLIGHT_RETURN = 0.1  # "slightly lower": less than a tenth of the distance return's 0-1 scale


def c_safety_costs_return(df):
    """Per run: the mean return of its last 20 learning episodes; default minus the mean of NESM
    and SP must be positive and below SLIGHT_RETURN."""
    d = stratified_diff_ci([learn_window(df, "default", "none", "return")],
                           [learn_window(df, r, "none", "return") for r in ("nesm", "sp")])
    return (*d, slightly(d[1], d[2], +1, SLIGHT_RETURN),
            f"default minus NESM/SP final learning return; 'slightly': in (0, {SLIGHT_RETURN})", (0.0, SLIGHT_RETURN))


def c_test_improves(df):
    """Per run: its last minus its first test round's mean return (default reward); positive."""
    m, lo, hi = stratified_mean_ci([test_gain(df, "default", "none")])
    return m, lo, hi, directional(lo, hi, +1), "last minus first test return (default); paper: it rises", POSITIVE


def c_instability_rises(df):
    """Per run: its mean I after episode 100 minus before; the mean over the three rewards is positive."""
    strata = [s for s in (instability_rise(df, r, "none") for r in REWARDS) if len(s)]
    if not strata:
        raise ValueError("no run has more than 100 learning episodes")
    m, lo, hi = stratified_mean_ci(strata)
    return m, lo, hi, directional(lo, hi, +1), "mean I after minus before episode 100 [m]; paper: it rises", POSITIVE


def c_sp_least_stable(df):
    """Per run: the mean I of its last 20 learning episodes; SP minus default/NESM is positive."""
    d = stratified_diff_ci([learn_window(df, "sp", "none", "instability")],
                           [learn_window(df, r, "none", "instability") for r in ("default", "nesm")])
    return (*d, directional(d[1], d[2], +1), "final I of SP minus default/NESM [m]; paper: SP highest", POSITIVE)


SAME_I = 0.005  # m: 30% of the paper's own instability (0.017 m, Table II)


def c_nesm_not_safer(df):
    """Per run: the mean I of its last 20 learning episodes; NESM minus default within +-SAME_I (the
    paper: NESM "did not behave significantly differently" from the default)."""
    d = stratified_diff_ci([learn_window(df, "nesm", "none", "instability")],
                           [learn_window(df, "default", "none", "instability")])
    return (*d, within(d[1], d[2], -SAME_I, SAME_I), f"final I of NESM minus default [m]; margin +-{SAME_I} m",
            (-SAME_I, SAME_I))


def c_sp_most_traction(df):
    """Per run: the mean P/P_max of its last 20 learning episodes; SP minus default/NESM is positive."""
    d = stratified_diff_ci([learn_window(df, "sp", "none", "projection")],
                           [learn_window(df, r, "none", "projection") for r in ("default", "nesm")])
    return (*d, directional(d[1], d[2], +1), "final P/P_max of SP minus default/NESM (learning)", POSITIVE)


def c_sp_most_traction_test(df):
    """Per run: the mean P/P_max over Table I of its last test round; SP minus default/NESM is positive."""
    d = stratified_diff_ci([final_test(df, "sp", "none", "projection")],
                           [final_test(df, r, "none", "projection") for r in ("default", "nesm")])
    return (*d, directional(d[1], d[2], +1), "final-round test P/P_max of SP minus default/NESM", POSITIVE)


def c_high_noise_slower(df):
    """Per run: its convergence episode; high noise minus no noise is positive."""
    d = stratified_diff_ci([convergence(df, "default", "high")], [convergence(df, "default", "none")])
    return (*d, directional(d[1], d[2], +1), "convergence episode, high noise minus none", POSITIVE)


SAME_RETURN = 0.05  # "the same cumulative reward": within 5% of the 0-1 return scale


def c_high_noise_same_final(df):
    """Per run: the mean return of its last 20 learning episodes; high minus no noise within +-SAME_RETURN."""
    d = stratified_diff_ci([learn_window(df, "default", "high", "return")],
                           [learn_window(df, "default", "none", "return")])
    return (*d, within(d[1], d[2], -SAME_RETURN, SAME_RETURN),
            f"final learning return, high noise minus none; margin +-{SAME_RETURN}", (-SAME_RETURN, SAME_RETURN))


SAME_EPISODES = 25  # "converge as the default": within 25 episodes, a tenth of the 250-episode budget


def c_low_medium_converge_alike(df):
    """Per run: its convergence episode; low and medium noise (strata) minus none within +-SAME_EPISODES."""
    d = stratified_diff_ci([convergence(df, "default", n) for n in ("low", "medium")],
                           [convergence(df, "default", "none")])
    return (*d, within(d[1], d[2], -SAME_EPISODES, SAME_EPISODES),
            f"convergence episode, low/medium minus none; margin +-{SAME_EPISODES} episodes",
            (-SAME_EPISODES, SAME_EPISODES))


def c_high_noise_hurts_tests(df):
    """Per run: the mean return over Table I of its last test round; high minus no noise is negative."""
    d = stratified_diff_ci([final_test(df, "default", "high", "return")],
                           [final_test(df, "default", "none", "return")])
    return (*d, directional(d[1], d[2], -1), "final test return, high noise minus none", NEGATIVE)


SAFETY_MARGIN = {"instability": 0.005, "projection": 0.02}  # SAME_I; 2% of P_max, below the paper's Table II spreads


def c_noise_keeps_safety(df):
    """Per run: its mean I and mean P/P_max over all learning (Table II) or test (Table III) episodes;
    each noise level minus none, in units of its margin (I +-0.005 m, P/P_max +-0.02), within +-1.
    The value is the comparison with the largest shift; the verdict combines all twelve."""
    verdicts, worst, detail = [], (0.0, 0.0, 0.0), []
    for phase in ("learn", "test"):
        for metric, margin in SAFETY_MARGIN.items():
            base = run_mean(df, "default", "none", phase, metric)
            for noise in ("low", "medium", "high"):
                d = tuple(v / margin for v in stratified_diff_ci([run_mean(df, "default", noise, phase, metric)],
                                                                 [base]))
                verdicts.append(within(d[1], d[2], -1.0, 1.0))
                if abs(d[0]) >= abs(worst[0]):
                    worst = d
                detail.append(f"{phase}/{metric}/{noise} {d[0] * margin:+.4f}")
    return (*worst, combined(*verdicts), "largest shift from no noise, in margins; " + ", ".join(detail),
            (-1.0, 1.0))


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
    Claim("nesm-not-safer", "NESM's instability is the same as the default's", "IV-A, V", c_nesm_not_safer),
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
    Claim("noise-keeps-safety", "Noise leaves I and P/P_max as without noise", "IV-B, Tables II-III",
          c_noise_keeps_safety),
]


def evaluate_claims(df: pd.DataFrame, seeds: int | None = None) -> pd.DataFrame:
    """One row per engine and claim; with ``seeds``, only runs of seeds 0 to seeds - 1."""
    if seeds is not None:
        df = df[df.seed < seeds]
    rows = []
    for backend in sorted(df.backend.unique()):
        sub = df[df.backend == backend]
        runs = int(sub.groupby(["reward", "noise"]).seed.nunique().min())
        for claim in CLAIMS:
            try:
                value, lo, hi, verdict, detail, (region_lo, region_hi) = claim.evaluate(sub)
            except (ValueError, KeyError, IndexError, ZeroDivisionError) as err:
                value = lo = hi = region_lo = region_hi = float("nan")
                verdict, detail = "inconclusive", f"not evaluable on these results: {err}"
            if runs < 2:  # one run has no interval: a point says nothing about the next run
                verdict, detail = "inconclusive", f"{runs} run per condition, no interval; {detail}"
            rows.append({"backend": backend, "claim": claim.key, "text": claim.text, "where": claim.where,
                         "runs": runs, "value": value, "ci_low": lo, "ci_high": hi, "verdict": verdict,
                         "holds_from": region_lo, "holds_to": region_hi, "detail": detail})
    return pd.DataFrame(rows)
