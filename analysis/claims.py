"""Every claim of the paper that has a number or a direction, evaluated per engine, run by run.

Each claim reduces every run to one number (its docstring says which), then compares conditions
with a stratified bootstrap over runs (:mod:`stairbench.benchmark.stats`): the run is the unit of replication,
as in rliable; episodes of one run are never pooled as independent samples.  The verdict is one of
three words:

* ``holds``: the 95% interval lies where the claim says (beyond zero on the claimed side; inside the
  equivalence margin; inside the band around the paper's value);
* ``contradicted``: the interval lies wholly where the claim says it should not (beyond zero on the
  other side; wholly outside the margin or band);
* ``inconclusive``: otherwise.  With three runs per condition many claims end here; that is what
  three runs can show.  Each inconclusive verdict carries ``runs_needed``: the runs per condition
  at which its interval would be decided if the per-run means and spreads stayed as observed
  (:func:`projected`; Colas et al., 2018), or "> 100", and ``would_be``, the verdict it would reach.

A claim whose quantity is the same in every run (a zero-width interval) is ``uninformative``
instead, whatever its interval says: no number of runs decides it (``no_spread``).

Margins and bands are declared next to their claims, each with its reason.

Readings.  The paper plots "cumulative reward R(tau)" and defines R(tau) as the distance return
(Eq. 4, the ``progress`` metric, 0 to 1 for every reward), so every claim about returns reads
``progress``; the shaped return (``return``: progress plus the reward's penalty terms) has one claim
of its own beside it.  What the paper reads off its smoothed curves (the start and end of Fig. 5a,
its convergence, its max bands) is judged on the same smoothing: each run's curve smoothed with
the package's ``ema`` at 0.95, the coefficient of the paper's learning curves.  I is the robot
centroid's (``instability``); every claim about I is also evaluated on the chassis origin's height
(``instability_chassis``), as a second, named reading.  Each row names its reading.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from stairbench.analysis.curves import EMA_LEARN, ema, per_seed, selection
from stairbench.benchmark.stats import stratified_diff_ci, stratified_mean_ci, stratified_statistic_ci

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
RETURN = "progress"  # R(tau) of Eq. 4, the distance return
CENTROID_I, CHASSIS_I = "instability", "instability_chassis"
PAPER_STEPS_PER_EPISODE = 40  # "10000 time steps that compares with 250 episodes"
PAPER_CONVERGENCE = 175  # episodes, "around 175 episodes"


def rows_of(df: pd.DataFrame, reward: str, noise: str) -> pd.DataFrame:
    return selection(df, ("rows", reward, noise), lambda: df[(df.reward == reward) & (df.noise == noise)])


def runs_of(df, reward, noise, metric) -> list[pd.Series]:
    """Each run's learning series of ``metric``; an error naming what is missing if there is none."""
    series = list(per_seed(rows_of(df, reward, noise), "learn", metric).values())
    if not series:
        raise ValueError(f"no {reward}-{noise} learning rows of {metric!r}")
    return series


def learn_window(df, reward, noise, metric, which="last") -> np.ndarray:
    """Per run: the mean of its last (or first) WINDOW learning episodes, unsmoothed."""
    return np.array(
        [
            (s.values[-WINDOW:] if which == "last" else s.values[:WINDOW]).mean()
            for s in runs_of(df, reward, noise, metric)
        ]
    )


def smoothed(df, reward, noise, metric=RETURN) -> list[np.ndarray]:
    """Per run: its learning curve smoothed as the paper's Fig. 5a (EMA 0.95)."""
    return [ema(s.values, EMA_LEARN) for s in runs_of(df, reward, noise, metric)]


def smoothed_start(df, reward, noise) -> np.ndarray:
    """Per run: the mean of its smoothed R(tau) over the first WINDOW episodes, the left end of Fig. 5a."""
    return np.array([c[:WINDOW].mean() for c in smoothed(df, reward, noise)])


def smoothed_end(df, reward, noise) -> np.ndarray:
    """Per run: its smoothed R(tau) at its last episode, the right end of Fig. 5a."""
    return np.array([c[-1] for c in smoothed(df, reward, noise)])


def convergence(df, reward, noise, unit="episodes") -> np.ndarray:
    """Per run: the episode from which its smoothed R(tau) stays at or above 95% of the smoothed
    curve's final value (a lucky early success does not count), or with ``unit="steps"`` the time
    step at which that episode ended."""
    rows = rows_of(df, reward, noise)
    rows = rows[(rows.phase == "learn") & (rows.metric == RETURN)]
    out = []
    for _, g in rows.groupby("seed"):
        g = g.sort_values("episode")
        curve = ema(g.value.values, EMA_LEARN)
        below = np.flatnonzero(curve < 0.95 * curve[-1])
        k = min(int(below[-1]) + 1 if len(below) else 0, len(g) - 1)
        out.append(k if unit == "episodes" else int(g.timestep.values[k]))
    if not out:
        raise ValueError(f"no {reward}-{noise} learning rows of {RETURN!r}")
    return np.array(out, dtype=float)


def test_round_gain(df, reward, noise) -> np.ndarray:
    """Per run: its last test round's mean R(tau) minus its first round's."""
    rows = rows_of(df, reward, noise)
    rows = rows[(rows.phase == "test") & (rows.metric == RETURN)]
    by_round = rows.groupby(["seed", "episode"]).value.mean()
    return np.array([g.iloc[-1] - g.iloc[0] for _, g in by_round.groupby(level="seed")])


def final_test(df, reward, noise, metric) -> np.ndarray:
    """Per run: the mean over the Table I staircases of its last test round."""
    rows = rows_of(df, reward, noise)
    rows = rows[(rows.phase == "test") & (rows.metric == metric)]
    if rows.empty:
        raise ValueError(f"no {reward}-{noise} test rows of {metric!r}")
    last = rows[rows.episode == rows.groupby("seed").episode.transform("max")]
    return last.groupby("seed").value.mean().values


def instability_rise(df, reward, noise, metric=CENTROID_I) -> np.ndarray:
    """Per run: its mean I after learning episode 100 minus its mean I before."""
    return np.array(
        [s.values[100:].mean() - s.values[:100].mean() for s in runs_of(df, reward, noise, metric) if len(s) > 100]
    )


def run_mean(df, reward, noise, phase, metric) -> np.ndarray:
    """Per run: the mean of a metric over all its episodes of one phase (Tables II and III, every episode)."""
    rows = rows_of(df, reward, noise)
    rows = rows[(rows.phase == phase) & (rows.metric == metric)]
    if rows.empty:
        raise ValueError(f"no {reward}-{noise} {phase} rows of {metric!r}")
    return rows.groupby("seed").value.mean().values


# ---- the claims ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Claim:
    key: str
    text: str
    where: str
    reading: str
    evaluate: Callable[[pd.DataFrame], tuple]  # -> (value, low, high, verdict, detail, (region low, high))


CONVERGENCE_BAND = (150, 200)  # episodes: "around 175", and "by 200 episodes ... converge"


def c_convergence(df):
    """Per run: its convergence episode on smoothed R(tau); the mean over the three rewards
    (strata) must lie in the band 175 +- 25 episodes."""
    m, lo, hi = stratified_mean_ci([convergence(df, r, "none") for r in REWARDS])
    return (
        m,
        lo,
        hi,
        within(lo, hi, *CONVERGENCE_BAND),
        f"band {list(CONVERGENCE_BAND)} episodes; paper: ~{PAPER_CONVERGENCE} (converged by 200)",
        CONVERGENCE_BAND,
    )


STEPS_BAND = tuple(e * PAPER_STEPS_PER_EPISODE for e in CONVERGENCE_BAND)


def c_convergence_steps(df):
    """Per run: the time step at which its convergence episode ended; the mean over the three
    rewards must lie in the band of 150-200 episodes at the paper's 40 steps per episode."""
    m, lo, hi = stratified_mean_ci([convergence(df, r, "none", "steps") for r in REWARDS])
    return (
        m,
        lo,
        hi,
        within(lo, hi, *STEPS_BAND),
        f"band {list(STEPS_BAND)} steps: the paper's {PAPER_CONVERGENCE} episodes x {PAPER_STEPS_PER_EPISODE} "
        "steps (10,000 steps ~ 250 episodes)",
        STEPS_BAND,
    )


def c_rise(df):
    """Per run: its smoothed R(tau) averaged over the first 20 episodes, and at its last episode;
    the three rewards are strata ("the NESM-based and SP policies ... vary from 0.5 at the
    beginning up to 1 at the end").  The start must lie in 0.5 +- 0.1, the end at or above 0.9."""
    first = stratified_mean_ci([smoothed_start(df, r, "none") for r in REWARDS])
    last = stratified_mean_ci([smoothed_end(df, r, "none") for r in REWARDS])
    verdict = combined(within(first[1], first[2], 0.4, 0.6), at_least(last[1], last[2], 0.9))
    return (
        last[0],
        last[1],
        last[2],
        verdict,
        (
            f"end of the smoothed curve >= 0.9, and its first {WINDOW} "
            f"episodes {first[0]:.2f} [{first[1]:.2f}, {first[2]:.2f}] in "
            "[0.4, 0.6]"
        ),
        (0.9, INF),
        [(*first, (0.4, 0.6)), (*last, (0.9, INF))],
    )


MAX_BAND_EPISODE = 100


def c_max_band(df):
    """Per reward: the max band of Fig. 5a at episode 100, i.e. the highest of its runs' smoothed
    R(tau) there; the lowest of the three rewards' must be at or above 0.9 ("max bands of learning
    curves reach the maximum return after 100 episodes for all types of reward").  The interval
    resamples runs within each reward; a maximum's bootstrap interval is short on its upper side."""
    strata = []
    for r in REWARDS:
        curves = smoothed(df, r, "none")
        if min(len(c) for c in curves) <= MAX_BAND_EPISODE:
            raise ValueError(f"a {r}-none run has no episode {MAX_BAND_EPISODE}")
        strata.append(np.array([c[MAX_BAND_EPISODE] for c in curves]))
    value, lo, hi = stratified_statistic_ci(
        strata, lambda *xs, axis=-1: np.minimum.reduce([np.max(x, axis=axis) for x in xs])
    )
    return (
        value,
        lo,
        hi,
        at_least(lo, hi, 0.9),
        f"lowest over rewards of the max band at episode {MAX_BAND_EPISODE}; paper: all reach ~1",
        (0.9, INF),
    )


SLIGHT_RETURN = 0.1  # "slightly lower": less than a tenth of the distance return's 0-1 scale


def safety_costs(df, metric):
    """Default minus the mean of NESM and SP, per run the mean of the last 20 learning episodes of
    ``metric``; the detail shows NESM and SP each beside the pooled value."""
    default = learn_window(df, "default", "none", metric)
    pooled = stratified_diff_ci([default], [learn_window(df, r, "none", metric) for r in ("nesm", "sp")])
    each = {r: stratified_diff_ci([default], [learn_window(df, r, "none", metric)]) for r in ("nesm", "sp")}
    detail = "; ".join(f"default minus {r.upper()} {v:.3f} [{lo:.3f}, {hi:.3f}]" for r, (v, lo, hi) in each.items())
    return (
        *pooled,
        slightly(pooled[1], pooled[2], +1, SLIGHT_RETURN),
        f"'slightly': in (0, {SLIGHT_RETURN}); {detail}",
        (0.0, SLIGHT_RETURN),
    )


def c_safety_costs_return(df):
    """Per run: the mean R(tau) of its last 20 learning episodes; default minus NESM/SP in (0, 0.1)."""
    return safety_costs(df, RETURN)


def c_safety_costs_shaped_return(df):
    """The same on the shaped return, the sum of every reward term the policy was trained on."""
    return safety_costs(df, "return")


def c_test_improves(df):
    """Per run: its last minus its first test round's mean R(tau) (default reward); positive."""
    m, lo, hi = stratified_mean_ci([test_round_gain(df, "default", "none")])
    return m, lo, hi, directional(lo, hi, +1), "last minus first test R(tau) (default); paper: it rises", POSITIVE


def c_instability_rises(df, metric=CENTROID_I):
    """Per run: its mean I after episode 100 minus before; the mean over the three rewards is positive."""
    strata = [s for s in (instability_rise(df, r, "none", metric) for r in REWARDS) if len(s)]
    if not strata:
        raise ValueError("no run has more than 100 learning episodes")
    m, lo, hi = stratified_mean_ci(strata)
    return m, lo, hi, directional(lo, hi, +1), "mean I after minus before episode 100 [m]; paper: it rises", POSITIVE


def c_sp_least_stable(df, metric=CENTROID_I):
    """Per run: the mean I of its last 20 learning episodes; SP minus default/NESM is positive."""
    d = stratified_diff_ci(
        [learn_window(df, "sp", "none", metric)], [learn_window(df, r, "none", metric) for r in ("default", "nesm")]
    )
    return (*d, directional(d[1], d[2], +1), "final I of SP minus default/NESM [m]; paper: SP highest", POSITIVE)


SAME_I = 0.005  # m: 30% of the paper's own instability (0.017 m, Table II)


def c_nesm_not_safer(df, metric=CENTROID_I):
    """Per run: the mean I of its last 20 learning episodes; NESM minus default within +-SAME_I (the
    paper: NESM "did not behave significantly differently" from the default)."""
    d = stratified_diff_ci([learn_window(df, "nesm", "none", metric)], [learn_window(df, "default", "none", metric)])
    return (
        *d,
        within(d[1], d[2], -SAME_I, SAME_I),
        f"final I of NESM minus default [m]; margin +-{SAME_I} m",
        (-SAME_I, SAME_I),
    )


def c_sp_most_traction(df):
    """Per run: the mean P/P_max of its last 20 learning episodes; SP minus default/NESM is positive."""
    d = stratified_diff_ci(
        [learn_window(df, "sp", "none", "projection")],
        [learn_window(df, r, "none", "projection") for r in ("default", "nesm")],
    )
    return (*d, directional(d[1], d[2], +1), "final P/P_max of SP minus default/NESM (learning)", POSITIVE)


def c_sp_most_traction_test(df):
    """Per run: the mean P/P_max over Table I of its last test round; SP minus default/NESM is positive."""
    d = stratified_diff_ci(
        [final_test(df, "sp", "none", "projection")],
        [final_test(df, r, "none", "projection") for r in ("default", "nesm")],
    )
    return (*d, directional(d[1], d[2], +1), "final-round test P/P_max of SP minus default/NESM", POSITIVE)


def c_high_noise_slower(df):
    """Per run: its convergence episode; high noise minus no noise is positive."""
    d = stratified_diff_ci([convergence(df, "default", "high")], [convergence(df, "default", "none")])
    return (*d, directional(d[1], d[2], +1), "convergence episode, high noise minus none", POSITIVE)


SAME_RETURN = 0.05  # "the same cumulative reward": within 5% of the 0-1 return scale


def c_high_noise_same_final(df):
    """Per run: the mean R(tau) of its last 20 learning episodes; high minus no noise within +-SAME_RETURN."""
    d = stratified_diff_ci([learn_window(df, "default", "high", RETURN)], [learn_window(df, "default", "none", RETURN)])
    return (
        *d,
        within(d[1], d[2], -SAME_RETURN, SAME_RETURN),
        f"final learning R(tau), high noise minus none; margin +-{SAME_RETURN}",
        (-SAME_RETURN, SAME_RETURN),
    )


SAME_EPISODES = 25  # "converge as the default": within 25 episodes, a tenth of the 250-episode budget


def c_low_medium_converge_alike(df):
    """Per run: its convergence episode; low and medium noise (strata) minus none within +-SAME_EPISODES."""
    d = stratified_diff_ci(
        [convergence(df, "default", n) for n in ("low", "medium")], [convergence(df, "default", "none")]
    )
    return (
        *d,
        within(d[1], d[2], -SAME_EPISODES, SAME_EPISODES),
        f"convergence episode, low/medium minus none; margin +-{SAME_EPISODES} episodes",
        (-SAME_EPISODES, SAME_EPISODES),
    )


def c_high_noise_hurts_tests(df):
    """Per run: the mean R(tau) over Table I of its last test round; high minus no noise is negative."""
    d = stratified_diff_ci([final_test(df, "default", "high", RETURN)], [final_test(df, "default", "none", RETURN)])
    return (*d, directional(d[1], d[2], -1), "final test R(tau), high noise minus none", NEGATIVE)


SAFETY_MARGIN = {"I": 0.005, "projection": 0.02}  # SAME_I; 2% of P_max, below the paper's Table II spreads


def c_noise_keeps_safety(df, metric=CENTROID_I):
    """Per run: its mean I and mean P/P_max over all learning (Table II) or test (Table III) episodes;
    each noise level minus none, in units of its margin (I +-0.005 m, P/P_max +-0.02), within +-1.
    The value is the comparison with the largest shift; the verdict combines all twelve."""
    verdicts, worst, detail, parts = [], (0.0, 0.0, 0.0), [], []
    for phase in ("learn", "test"):
        for measure, margin in ((metric, SAFETY_MARGIN["I"]), ("projection", SAFETY_MARGIN["projection"])):
            base = run_mean(df, "default", "none", phase, measure)
            for noise in ("low", "medium", "high"):
                mean, lo, hi = stratified_diff_ci([run_mean(df, "default", noise, phase, measure)], [base])
                d = (mean / margin, lo / margin, hi / margin)
                verdicts.append(within(d[1], d[2], -1.0, 1.0))
                parts.append((*d, (-1.0, 1.0)))
                if abs(d[0]) >= abs(worst[0]):
                    worst = d
                detail.append(f"{phase}/{measure}/{noise} {d[0] * margin:+.4f}")
    return (
        *worst,
        combined(*verdicts),
        "largest shift from no noise, in margins; " + ", ".join(detail),
        (-1.0, 1.0),
        parts,
    )


def on_chassis(fn):
    """The same claim on the chassis origin's I."""
    return lambda df: fn(df, metric=CHASSIS_I)


EQ4, SHAPED, SMOOTHED = "R(tau), Eq. 4", "shaped return", "R(tau), Eq. 4, EMA 0.95"
G_I, O_I, P = "I at the centroid G", "I at the chassis origin", "P/P_max"
CLAIMS = [
    Claim(
        "convergence-175",
        "The default, NESM and SP policies converge after about 175 learning episodes.",
        "IV-A, Fig. 5a",
        SMOOTHED,
        c_convergence,
    ),
    Claim(
        "convergence-175-steps",
        "The policies converge after about 7,000 time steps (175 episodes of the paper's 40 steps).",
        "IV-A, IV",
        SMOOTHED,
        c_convergence_steps,
    ),
    Claim(
        "return-0.5-to-1",
        "The mean learning return rises from about 0.5 at the start to about 1 at the end.",
        "IV-A, Fig. 5a",
        SMOOTHED,
        c_rise,
    ),
    Claim(
        "max-band-1-by-100",
        "For every reward, the best run reaches the maximum return by episode 100.",
        "IV-A, Fig. 5a",
        SMOOTHED,
        c_max_band,
    ),
    Claim(
        "safety-lowers-return",
        "The safety rewards (NESM, SP) end with slightly lower returns than the default.",
        "IV-A",
        EQ4,
        c_safety_costs_return,
    ),
    Claim(
        "safety-lowers-shaped-return",
        "The safety rewards (NESM, SP) end with slightly lower returns than the default.",
        "IV-A",
        SHAPED,
        c_safety_costs_shaped_return,
    ),
    Claim(
        "test-return-rises",
        "The test return on the Table I staircases rises during learning.",
        "IV-A, Fig. 5b",
        EQ4,
        c_test_improves,
    ),
    Claim(
        "instability-rises-after-100",
        "The instability I rises after learning episode 100.",
        "IV-A, Fig. 6a",
        G_I,
        c_instability_rises,
    ),
    Claim(
        "instability-rises-after-100-chassis",
        "The instability I rises after learning episode 100.",
        "IV-A, Fig. 6a",
        O_I,
        on_chassis(c_instability_rises),
    ),
    Claim(
        "sp-least-stable",
        "By the end of learning, SP has the highest instability of the three rewards.",
        "IV-A, Fig. 6",
        G_I,
        c_sp_least_stable,
    ),
    Claim(
        "sp-least-stable-chassis",
        "By the end of learning, SP has the highest instability of the three rewards.",
        "IV-A, Fig. 6",
        O_I,
        on_chassis(c_sp_least_stable),
    ),
    Claim(
        "nesm-not-safer", "NESM ends with the same instability as the default reward.", "IV-A, V", G_I, c_nesm_not_safer
    ),
    Claim(
        "nesm-not-safer-chassis",
        "NESM ends with the same instability as the default reward.",
        "IV-A, V",
        O_I,
        on_chassis(c_nesm_not_safer),
    ),
    Claim(
        "sp-highest-projection",
        "SP keeps the highest P/P_max of the three rewards during learning.",
        "IV-A, Fig. 7a",
        P,
        c_sp_most_traction,
    ),
    Claim(
        "sp-highest-projection-test",
        "SP keeps the highest P/P_max of the three rewards in the tests.",
        "IV-A, Fig. 7b",
        P,
        c_sp_most_traction_test,
    ),
    Claim("high-noise-slower", "High sensor noise slows convergence.", "IV-B, Fig. 8a", SMOOTHED, c_high_noise_slower),
    Claim(
        "high-noise-same-final",
        "With high sensor noise, learning ends at the same return as without noise.",
        "IV-B, Fig. 8a",
        EQ4,
        c_high_noise_same_final,
    ),
    Claim(
        "low-medium-noise-alike",
        "With low or medium sensor noise, learning converges as fast as without noise.",
        "IV-B, Fig. 8a",
        SMOOTHED,
        c_low_medium_converge_alike,
    ),
    Claim(
        "high-noise-hurts-tests",
        "High sensor noise lowers the final test return.",
        "IV-B, Fig. 8b",
        EQ4,
        c_high_noise_hurts_tests,
    ),
    Claim(
        "noise-keeps-safety",
        "Sensor noise leaves I and P/P_max as they are without noise.",
        "IV-B, Tables II-III",
        f"{G_I}; {P}",
        c_noise_keeps_safety,
    ),
    Claim(
        "noise-keeps-safety-chassis",
        "Sensor noise leaves I and P/P_max as they are without noise.",
        "IV-B, Tables II-III",
        f"{O_I}; {P}",
        on_chassis(c_noise_keeps_safety),
    ),
]


# the claims that compare the paper's rewards with each other, without noise: each learner has them
REWARD_CLAIMS = (
    "safety-lowers-return",
    "safety-lowers-shaped-return",
    "sp-least-stable",
    "sp-least-stable-chassis",
    "nesm-not-safer",
    "nesm-not-safer-chassis",
    "sp-highest-projection",
    "sp-highest-projection-test",
)


# ---- how many runs would decide an inconclusive verdict -------------------------------------------
MAX_RUNS = 100


def decide(lo: float, hi: float, region: tuple[float, float]) -> str:
    """The verdict of an interval against the region where its claim holds."""
    if region[0] <= lo and hi <= region[1]:
        return "holds"
    if hi < region[0] or lo > region[1]:
        return "contradicted"
    return "inconclusive"


def projected(value: float, lo: float, hi: float, runs: int, at: int) -> tuple[float, float]:
    """The interval at ``at`` runs per condition if the per-run means and spreads stayed as observed
    at ``runs``: each side of the interval shrinks as sqrt(runs / at), as the standard error of a
    mean, or of a difference of means with equal runs per condition, does (the normal or Welch
    approximation; a bootstrap interval of a maximum shrinks otherwise, so for the max-band claim it
    is a rough guide)."""
    k = np.sqrt(runs / at)
    return value - (value - lo) * k, value + (hi - value) * k


def runs_to_decide(
    value: float, lo: float, hi: float, region: tuple[float, float], runs: int
) -> tuple[int | None, str]:
    """The fewest runs per condition at which the projected interval lies inside or wholly outside
    ``region``, and the verdict it would then be; (None, "") past MAX_RUNS, and for an interval of
    no width (every run the same), which more runs would not narrow: the claim's own verdict, not
    the closed region, decides on its edge (a difference of exactly 0 is not "slightly lower")."""
    if lo == hi:
        return None, ""
    for at in range(runs + 1, MAX_RUNS + 1):
        verdict = decide(*projected(value, lo, hi, runs, at), region)
        if verdict != "inconclusive":
            return at, verdict
    return None, ""


def runs_needed(value, lo, hi, region, parts, runs: int) -> tuple[int | None, str]:
    """:func:`runs_to_decide` of a claim; a claim that combines several intervals (``parts``) is
    contradicted once any part is, and holds once every part does."""
    if not parts:
        return runs_to_decide(value, lo, hi, region, runs)
    each = [runs_to_decide(v, lo, hi, r, runs) for v, lo, hi, r in parts]
    against = [n for n, verdict in each if verdict == "contradicted" and n is not None]
    if against:
        return min(against), "contradicted"
    needed = [n for n, _ in each if n is not None]
    if len(needed) < len(each):
        return None, ""
    return max(needed), "holds"


NO_SPREAD = "uninformative: never decided by more runs (no spread)"


def no_spread(value: float, lo: float, hi: float) -> bool:
    """A claim's quantity that is the same in every run (a zero-width interval): no data can decide it."""
    return bool(np.isfinite(value) and lo == hi == value)


def needed_label(n: int | None) -> str:
    return f"> {MAX_RUNS}" if n is None else str(n)


def evaluate_claims(df: pd.DataFrame, seeds: int | None = None, claims: list[Claim] | None = None) -> pd.DataFrame:
    """One row per engine and claim (``claims``, default the paper's); with ``seeds``, only runs of
    seeds 0 to seeds - 1."""
    if seeds is not None:
        df = df[df.seed < seeds]
    rows = []
    for backend in sorted(df.backend.unique()):
        sub = df[df.backend == backend]
        runs = int(sub.groupby(["reward", "noise"]).seed.nunique().min())
        for claim in CLAIMS if claims is None else claims:
            needed, would_be = "", ""
            try:
                value, lo, hi, verdict, detail, (region_lo, region_hi), *parts = claim.evaluate(sub)
                evaluable = True
            except (ValueError, KeyError, IndexError, ZeroDivisionError) as err:
                value = lo = hi = region_lo = region_hi = float("nan")
                verdict, detail, evaluable, parts = "inconclusive", f"not evaluable on these results: {err}", False, []
            region = (region_lo, region_hi)
            if evaluable or runs < 2:
                verdict, needed, would_be, detail = settled(
                    verdict, value, lo, hi, region, parts[0] if parts else None, runs, detail
                )
            interval = (value, lo, hi)
            rows.append(claim_row(backend, claim, runs, interval, verdict, needed, would_be, evaluable, region, detail))
    return pd.DataFrame(rows)


def settled(verdict: str, value, lo, hi, region, parts, runs: int, detail: str) -> tuple[str, str, str, str]:
    """A claim's verdict as reported, its runs needed, what they would decide, and its detail: with
    fewer than 2 runs, inconclusive (a point says nothing about the next run); with no spread,
    uninformative; inconclusive, with the runs per condition that would decide it."""
    if runs < 2:
        return "inconclusive", "", "", f"{runs} run per condition, no interval; {detail}"
    if no_spread(value, lo, hi):
        return "uninformative", "", "", f"{NO_SPREAD}: {value:.4g} in every run; {detail}"
    if verdict == "inconclusive":
        n, would_be = runs_needed(value, lo, hi, region, parts, runs)
        return verdict, needed_label(n), would_be, detail
    return verdict, "", "", detail


def claim_row(
    backend: str,
    claim,
    runs: int,
    interval,
    verdict: str,
    needed: str,
    would_be: str,
    evaluable: bool,
    region,
    detail: str,
) -> dict:
    """One row of ``claims.csv``: ``claim`` is anything with a key, text, where and reading."""
    value, lo, hi = interval
    return {
        "backend": backend,
        "claim": claim.key,
        "text": claim.text,
        "where": claim.where,
        "reading": claim.reading,
        "runs": runs,
        "value": value,
        "ci_low": lo,
        "ci_high": hi,
        "verdict": verdict,
        "runs_needed": needed,
        "would_be": would_be,
        "evaluable": evaluable,
        "holds_from": region[0],
        "holds_to": region[1],
        "detail": detail,
    }
