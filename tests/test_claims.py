"""The verdict logic on synthetic runs: the run is the unit, and three words say what runs can show."""

import numpy as np
import pandas as pd
import pytest

from stairbench.analysis.claims import (
    CLAIMS,
    c_nesm_not_safer,
    c_sp_most_traction,
    directional,
    evaluate_claims,
    slightly,
    within,
)
from stairbench.benchmark.stats import (
    iqm,
    matched_diff_ci,
    probability_of_improvement,
    stratified_diff_ci,
    stratified_mean_ci,
)

COLUMNS = ["backend", "reward", "noise", "seed", "phase", "stair", "episode", "update", "timestep", "metric", "value"]


def learning_rows(reward: str, metric: str, run_means: list[float], episodes: int, jitter: float = 1e-4):
    """Tidy learning rows: run ``k`` has ``episodes`` episodes scattered tightly around run_means[k]."""
    rng = np.random.default_rng(len(run_means) * 1000 + episodes)
    rows = []
    for seed, mean in enumerate(run_means):
        for e, v in enumerate(mean + jitter * rng.standard_normal(episodes)):
            rows.append(("mujoco", reward, "none", seed, "learn", "random", e, 0, e, metric, float(v)))
    return rows


def frame(*groups) -> pd.DataFrame:
    return pd.DataFrame([r for g in groups for r in g], columns=COLUMNS)


@pytest.mark.parametrize("episodes", [20, 2000])
def test_runs_that_disagree_in_sign_are_inconclusive_however_many_episodes(episodes):
    """Pooling 2000 episodes per run would make any difference look certain; per run it is not."""
    base = [0.90, 0.90, 0.90, 0.90, 0.90]
    sp = [0.95, 0.86, 0.94, 0.87, 0.93]  # per-run differences +0.05, -0.04, +0.04, -0.03, +0.03
    df = frame(
        learning_rows("sp", "projection", sp, episodes),
        *(learning_rows(r, "projection", base, episodes) for r in ("default", "nesm")),
    )
    _value, lo, hi, verdict, _, _ = c_sp_most_traction(df)
    assert verdict == "inconclusive"
    assert lo < 0 < hi
    pooled_lo = np.percentile(
        np.random.default_rng(0).choice(np.repeat(np.array(sp) - 0.9, episodes), (2000, len(sp) * episodes)).mean(1),
        2.5,
    )
    if episodes == 2000:
        assert pooled_lo > 0  # what pooled episodes would have claimed


def test_consistently_separated_runs_hold_and_the_reverse_contradicts():
    base = [0.90, 0.91, 0.89, 0.90]
    higher = [0.97, 0.98, 0.96, 0.97]
    lower = [0.80, 0.81, 0.79, 0.80]
    for sp, expected in ((higher, "holds"), (lower, "contradicted")):
        df = frame(
            learning_rows("sp", "projection", sp, 30),
            *(learning_rows(r, "projection", base, 30) for r in ("default", "nesm")),
        )
        assert c_sp_most_traction(df)[3] == expected


def test_an_equivalence_inside_its_margin_holds_and_a_wide_one_is_inconclusive():
    default = [0.004, 0.005, 0.006, 0.005, 0.004, 0.006]
    close = [0.005, 0.006, 0.005, 0.004, 0.005, 0.006]  # differences within 1 mm; margin 5 mm
    spread = [0.000, 0.014, 0.001, 0.013, 0.000, 0.012]  # mean difference small, runs all over
    df = frame(learning_rows("default", "instability", default, 30), learning_rows("nesm", "instability", close, 30))
    assert c_nesm_not_safer(df)[3] == "holds"
    df = frame(learning_rows("default", "instability", default, 30), learning_rows("nesm", "instability", spread, 30))
    assert c_nesm_not_safer(df)[3] == "inconclusive"
    far = [0.020, 0.021, 0.019, 0.020, 0.022, 0.020]
    df = frame(learning_rows("default", "instability", default, 30), learning_rows("nesm", "instability", far, 30))
    assert c_nesm_not_safer(df)[3] == "contradicted"


def test_verdict_rules():
    assert directional(0.1, 0.3, +1) == "holds" and directional(0.1, 0.3, -1) == "contradicted"
    assert directional(-0.1, 0.3, +1) == "inconclusive"
    assert within(-0.01, 0.02, -0.05, 0.05) == "holds" and within(0.06, 0.1, -0.05, 0.05) == "contradicted"
    assert within(0.01, 0.08, -0.05, 0.05) == "inconclusive"
    # "slightly lower": a difference of 0.85 on a 0-1 scale is not slight
    assert slightly(0.80, 0.90, +1, 0.1) == "contradicted" and slightly(0.02, 0.06, +1, 0.1) == "holds"
    assert slightly(-0.05, 0.05, +1, 0.1) == "inconclusive"


def test_stratified_bootstrap_resamples_within_strata():
    # two strata whose means differ a lot: a pooled resample would mix them, a stratified one cannot
    a = [np.array([1.0, 1.1, 0.9]), np.array([10.0, 10.1, 9.9])]
    b = [np.array([0.0, 0.1, -0.1])]
    value, lo, hi = stratified_diff_ci(a, b)
    assert value == pytest.approx(5.5)
    assert 5.3 < lo < value < hi < 5.7


@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_the_matched_difference_compares_each_staircase_with_itself():
    """Side a is faster on each staircase it shares with b; b also climbs a long staircase
    a never climbs, which a pooled mean would count against b, and one of a's runs has no value
    on the second staircase."""
    nan = np.nan
    a = np.array([[10.0, 20.0, nan], [10.5, nan, nan], [9.5, 20.5, nan]])
    b = np.array([[12.0, 22.0, 60.0], [12.5, 22.5, 61.0], [11.5, 21.5, 59.0]])
    value, lo, hi = matched_diff_ci(a, b)
    assert value == pytest.approx((-2.0 - 1.75) / 2)  # staircase 1: 20.25 vs 22
    assert lo <= value <= hi < 0
    assert np.isnan(matched_diff_ci(a[:, 2:], b[:, 2:])).all()  # no staircase both climbed
    assert np.isnan(matched_diff_ci(a[:0], b)).all()


@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_a_condition_without_runs_gives_no_number_and_no_warning():
    """An incomplete tree's missing condition: its interval is not a number, said without numpy's
    "Mean of empty slice"."""
    value, lo, hi = stratified_mean_ci([np.array([0.2, 0.4]), np.array([])])
    assert np.isnan([value, lo, hi]).all()
    assert stratified_mean_ci([np.array([0.2, 0.4])])[0] == pytest.approx(0.3)


def test_iqm_and_probability_of_improvement():
    assert iqm(np.array([0.0, 1.0, 2.0, 3.0, 100.0, 4.0, 5.0, 6.0])) == pytest.approx(3.5)
    p, lo, hi = probability_of_improvement([1.0, 1.0, 1.0], [0.0, 0.0, 0.0])
    assert (p, lo, hi) == (1.0, 1.0, 1.0)
    p, _, _ = probability_of_improvement([1.0, 0.0], [1.0, 0.0])
    assert p == pytest.approx(0.5)


@pytest.mark.filterwarnings("error::RuntimeWarning")  # the synthetic grid lacks the noise conditions: no warning for it
def test_every_verdict_is_one_of_three_words_and_seeds_can_be_cut():
    df = frame(
        *(
            learning_rows(r, m, [0.5, 0.6, 0.7], 120)
            for r in ("default", "nesm", "sp")
            for m in ("return", "instability", "projection")
        )
    )
    claims = evaluate_claims(df)
    assert set(claims.verdict) <= {"holds", "contradicted", "inconclusive"}
    assert set(evaluate_claims(df, seeds=2).runs) == {2}


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # the synthetic grid lacks the noise conditions
def test_one_run_per_condition_decides_nothing():
    df = frame(
        learning_rows("sp", "projection", [0.99], 30),
        *(learning_rows(r, "projection", [0.5], 30) for r in ("default", "nesm")),
    )
    claims = evaluate_claims(df).set_index("claim")
    assert claims.loc["sp-highest-projection", "value"] > 0.4
    assert claims.loc["sp-highest-projection", "verdict"] == "inconclusive"


def synthetic_tree(penalty_scale: float) -> pd.DataFrame:
    """Every condition of the paper, 4 runs of 150 learning episodes and 10 test rounds: R(tau)
    (``progress``) rises from 0.5 to 1, and the shaped return adds NESM's and SP's penalties,
    scaled by ``penalty_scale``."""
    rng = np.random.default_rng(7)
    conditions = [
        ("default", "none"),
        ("nesm", "none"),
        ("sp", "none"),
        ("default", "low"),
        ("default", "medium"),
        ("default", "high"),
    ]
    rows = []
    for reward, noise in conditions:
        penalty = {"default": 0.0, "nesm": -0.01, "sp": -0.4}[reward] * penalty_scale
        for seed in range(4):
            for e in range(150):
                progress = float(np.clip(0.5 + 0.5 * min(1.0, e / 90) + 0.05 * rng.standard_normal(), 0, 1))
                for metric, value in (
                    ("progress", progress),
                    ("return", progress + penalty),
                    ("instability", 0.004 + 0.001 * rng.random()),
                    ("instability_chassis", 0.002 + 0.001 * rng.random()),
                    ("projection", 0.93 + 0.01 * rng.random()),
                    ("length", 60.0),
                ):
                    rows.append(
                        ("mujoco", reward, noise, seed, "learn", "random", e, e // 2, 60 * (e + 1), metric, value)
                    )
            for k in range(10):
                for stair in ("small", "medium", "big"):
                    progress = min(1.0, 0.3 + 0.08 * k)
                    for metric, value in (
                        ("progress", progress),
                        ("return", progress + 40 * penalty),
                        ("instability", 0.004),
                        ("instability_chassis", 0.002),
                        ("projection", 0.95),
                    ):
                        rows.append(("mujoco", reward, noise, seed, "test", stair, k, 1 + 8 * k, 0, metric, value))
    return pd.DataFrame(rows, columns=COLUMNS)


def test_a_hundredfold_penalty_leaves_every_eq4_verdict_unchanged():
    """The return claims read R(tau) of Eq. 4, the distance return, whatever the penalty weighs;
    only the shaped-return reading moves."""
    base, heavy = (evaluate_claims(synthetic_tree(s)).set_index("claim") for s in (1.0, 100.0))
    eq4 = [k for k in base.index if "Eq. 4" in base.loc[k, "reading"]]
    assert len(eq4) >= 10 and base.loc[eq4, "evaluable"].all()
    assert (base.loc[eq4, "verdict"] == heavy.loc[eq4, "verdict"]).all()
    assert base.loc[eq4, "value"].values == pytest.approx(heavy.loc[eq4, "value"].values)
    shaped = "safety-lowers-shaped-return"
    eq4_gap = base.loc["safety-lowers-return", "value"]
    assert heavy.loc[shaped, "value"] - eq4_gap == pytest.approx(100 * (base.loc[shaped, "value"] - eq4_gap))
    assert heavy.loc[shaped, "verdict"] == "contradicted"


def test_smoothed_claims_read_the_ema_curve_not_the_raw_episodes():
    """ "0.5 at the beginning" is read off the EMA-0.95 curve, which starts at the first episode
    and lags the raw rise; convergence comes in episodes and in the steps those episodes ended at."""
    from stairbench.analysis.claims import convergence, smoothed_start
    from stairbench.analysis.curves import ema

    df = synthetic_tree(1.0)
    raw_first = (
        df[
            (df.phase == "learn")
            & (df.metric == "progress")
            & (df.reward == "default")
            & (df.noise == "none")
            & (df.episode < 20)
        ]
        .groupby("seed")
        .value.mean()
        .values
    )
    start = smoothed_start(df, "default", "none")
    assert (start < raw_first).all()
    one = (
        df[
            (df.phase == "learn")
            & (df.metric == "progress")
            & (df.reward == "default")
            & (df.noise == "none")
            & (df.seed == 0)
        ]
        .sort_values("episode")
        .value.values
    )
    assert start[0] == pytest.approx(ema(one, 0.95)[:20].mean())
    episodes, steps = convergence(df, "default", "none"), convergence(df, "default", "none", "steps")
    assert steps == pytest.approx(60 * (episodes + 1))


def test_a_claim_whose_quantity_has_no_spread_is_uninformative_however_many_runs():
    """Every run of every condition at the same projection: the difference is 0 [0, 0], which no
    number of runs moves, so the claim says so instead of asking for "> 100" runs."""
    same = [0.9] * 5
    df = frame(*(learning_rows(r, "projection", same, 30, jitter=0.0) for r in ("sp", "default", "nesm")))
    row = evaluate_claims(df, claims=[c for c in CLAIMS if c.key == "sp-highest-projection"]).iloc[0]
    assert row.ci_low == row.ci_high == row.value
    assert row.verdict == "uninformative" and row.runs_needed == ""
    assert row.detail.startswith("uninformative: never decided by more runs (no spread)")
    # the same rows with a spread over runs are decided as before
    spread = frame(
        learning_rows("sp", "projection", [0.95, 0.96, 0.97, 0.95, 0.96], 30),
        *(learning_rows(r, "projection", same, 30) for r in ("default", "nesm")),
    )
    assert c_sp_most_traction(spread)[3] == "holds"
