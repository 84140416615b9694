"""Descent, the follow-up's task: the paper's tables, figures and claims asked again of it, the
follow-up's own claim, the pitch rate, the headline, generalisation and transfer.

Everything goes under ``<out>/descent/`` and reads the tree's ``descent/`` runs only; REPORT.md
gets a short section and ``descent/REPORT.md`` the whole of it.  What is asked, and with which
margins, was declared in REPRODUCE.md ("Descent") before any descent run:

* the paper's claims, with the same verdicts, readings and margins, marked as asked of descent;
* a claim about the course of learning is **uninformative** in an engine whose untrained policy
  already returns at least ``UNINFORMATIVE_AT`` (the mean R(tau) of each run's first
  ``START_EPISODES`` learning episodes, over every run of the engine): learning has no distance
  to gain there;
* the follow-up's claim, ``pitch-rate-lowers-peak``.

The run (seed) is the unit of every interval, as in ascent.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pandas as pd

from stairbench.analysis.claims import (INF, NEGATIVE, RETURN, Claim, at_least, combined, directional,
                                        final_test)
from stairbench.analysis.figures import REWARD_LINES, draw
from stairbench.benchmark.stats import mean_ci, stratified_diff_ci

TASK = "descent"
START_EPISODES = 20
UNINFORMATIVE_AT = 0.95
SAME_RETURN_MARGIN = 0.05  # ascent's margin for "the same return"
HEADLINE_RETURN = 0.9
# the paper's claims about how learning proceeds: they need a distance left to learn
LEARNING_COURSE = ("convergence-175", "convergence-175-steps", "return-0.5-to-1", "max-band-1-by-100",
                   "test-return-rises", "high-noise-slower", "low-medium-noise-alike")
PEAK = "peak_pitch_rate"
FIGURES = {
    "fig_pitch_rate": (PEAK, "peak |pitch rate| [rad/s]"),
    "fig_vertical_accel": ("peak_vertical_accel", "peak vertical accel. [m/s^2]"),
}


def c_pitch_rate_lowers_peak(df):
    """Per run: the mean over Table I of its last test round's peak pitch rate, and of its R(tau).
    pitch-rate minus default: the peak below 0, and R(tau) not below -SAME_RETURN_MARGIN."""
    peak = stratified_diff_ci([final_test(df, "pitch-rate", "none", PEAK)], [final_test(df, "default", "none", PEAK)])
    ret = stratified_diff_ci([final_test(df, "pitch-rate", "none", RETURN)],
                             [final_test(df, "default", "none", RETURN)])
    verdict = combined(directional(peak[1], peak[2], -1), at_least(ret[1], ret[2], -SAME_RETURN_MARGIN))
    detail = (f"final test peak pitch rate, pitch-rate minus default {peak[0]:+.3f} [{peak[1]:+.3f}, {peak[2]:+.3f}] "
              f"rad/s (< 0); R(tau) {ret[0]:+.3f} [{ret[1]:+.3f}, {ret[2]:+.3f}] (>= -{SAME_RETURN_MARGIN})")
    return (*peak, verdict, detail, NEGATIVE, [(*peak, NEGATIVE), (*ret, (-SAME_RETURN_MARGIN, INF))])


FOLLOW_UP = Claim("pitch-rate-lowers-peak",
                  "The follow-up's claim: against the default reward, pitch-rate lowers the peak pitch rate on "
                  "Table I without losing R(tau).",
                  "follow-up, IEEE RAM 2021", "peak pitch rate over substeps; R(tau), Eq. 4", c_pitch_rate_lowers_peak)


def untrained_return(df: pd.DataFrame) -> pd.DataFrame:
    """Per engine: the mean R(tau) of each run's first START_EPISODES learning episodes (the
    untrained policy on the generator's staircases), mean [95% interval] over runs."""
    rows = df[(df.phase == "learn") & (df.metric == RETURN) & (df.episode < START_EPISODES)]
    out = []
    for backend, g in rows.groupby("backend"):
        per_run = g.groupby(["reward", "noise", "seed"]).value.mean().values
        m, lo, hi = mean_ci(per_run)
        out.append({"backend": backend, "untrained": m, "lo": lo, "hi": hi, "runs": len(per_run)})
    return pd.DataFrame(out)


def mark_uninformative(claims: pd.DataFrame, untrained: pd.DataFrame) -> pd.DataFrame:
    """The course-of-learning claims of every engine whose untrained policy returns UNINFORMATIVE_AT
    or more become ``uninformative``, with the reason in their detail."""
    claims = claims.copy()
    for row in untrained.itertuples(index=False):
        if row.untrained < UNINFORMATIVE_AT:
            continue
        hit = (claims.backend == row.backend) & claims.claim.isin(LEARNING_COURSE) & claims.evaluable
        reason = (f"uninformative: the untrained policy already returns {row.untrained:.3f} [{row.lo:.3f}, {row.hi:.3f}] "
                  f"(first {START_EPISODES} learning episodes, {row.runs} runs), >= {UNINFORMATIVE_AT}; ")
        claims.loc[hit, "detail"] = reason + claims.loc[hit, "detail"].astype(str)
        claims.loc[hit, ["verdict", "runs_needed", "would_be"]] = ["uninformative", "", ""]
    return claims


def descent_claims(df: pd.DataFrame, config: str, claims_at_every_level) -> pd.DataFrame:
    """The paper's claims and the follow-up's, asked of descent at every level of runs, marked."""
    from stairbench.analysis.claims import CLAIMS

    claims = claims_at_every_level(df, config, CLAIMS + [FOLLOW_UP])
    claims = mark_uninformative(claims, untrained_return(df))
    paper = claims.claim != FOLLOW_UP.key
    claims.loc[paper, "text"] = "Asked of descent: " + claims.loc[paper, "text"]
    return claims.assign(task=TASK, source=np.where(paper, "paper, asked of descent", "follow-up"))


def final_policies(evaluations: pd.DataFrame) -> pd.DataFrame:
    """Per run: the final policy on Table I in its own engine, each metric's mean over the three
    staircases (the evaluation, not the learning's test rounds: the same deterministic policy)."""
    own = evaluations[(evaluations.test_backend == evaluations.backend) & (evaluations.set == "table1")]
    return own.groupby(["backend", "reward", "noise", "seed", "metric"]).value.mean().unstack("metric").reset_index()


def interval_text(values) -> str:
    m, lo, hi = mean_ci(np.asarray(values, dtype=float))
    return f"{m:.2f} [{lo:.2f}, {hi:.2f}] (n={len(values)})"


def fixed_postures(calibration: Path, backend: str) -> dict[str, str]:
    """Flat flippers and the best fixed posture on Table I from ``stairbench calibrate --task
    descent`` (the staircase the unit, n = 3), where that calibration is stored."""
    rows_path, postures_path = calibration / f"{backend}-descent.csv", calibration / f"{backend}-descent_postures.csv"
    if not (rows_path.exists() and postures_path.exists()):
        return {"flat flippers": "not calibrated", "best fixed posture": "not calibrated"}
    rows = pd.read_csv(rows_path)
    flat = rows[(rows.probe == "flat") & (rows.metric == PEAK)].value.values
    postures = pd.read_csv(postures_path)
    best = postures.loc[postures["peak pitch rate"].idxmin()]
    return {"flat flippers": interval_text(flat),
            "best fixed posture": f"{best['peak pitch rate']:.2f} [{best.peak_lo:.2f}, {best.peak_hi:.2f}] (n=3; "
                                  f"{best.front:+.2f}, {best.rear:+.2f} rad)"}


def headline(df: pd.DataFrame, finals: pd.DataFrame, calibration: Path) -> pd.DataFrame:
    """Per engine: how many default-reward runs end (last test round) at R(tau) >= 0.9 with no
    tip-over, at seeds 0-2 and over every seed; and the peak pitch rate on Table I of the final
    pitch-rate and default policies, beside flat flippers and the best fixed posture."""
    tests = df[(df.phase == "test") & (df.reward == "default") & (df.noise == "none")]
    last = tests[tests.episode == tests.groupby(["backend", "seed"]).episode.transform("max")]
    per_run = last.pivot_table(index=["backend", "seed"], columns="metric", values="value", aggfunc="mean")
    out = []
    for backend, g in per_run.groupby(level="backend"):
        ok = (g[RETURN] >= HEADLINE_RETURN) & (g.get("tipped_over", 0) == 0)
        first = ok[g.index.get_level_values("seed") < 3]
        row = {"backend": backend, "seeds 0-2": f"{int(first.sum())} of {len(first)}",
               "verdict (2 of 3)": "holds" if first.sum() >= 2 else "does not hold",
               "all seeds": f"{int(ok.sum())} of {len(ok)}"}
        own = finals[finals.backend == backend]
        for reward in ("pitch-rate", "default"):
            peaks = own[(own.reward == reward) & (own.noise == "none")][PEAK].dropna().values
            row[f"{reward} policies"] = interval_text(peaks) if len(peaks) else "no runs"
        row.update(fixed_postures(calibration, backend))
        out.append(row)
    return pd.DataFrame(out)


def write_descent_figures(df: pd.DataFrame, out_dir: Path) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    import matplotlib.pyplot as plt

    for name, (metric, ylabel) in FIGURES.items():
        fig = draw(df, metric, REWARD_LINES, ylabel, f"Descent: each episode's {ylabel}, over every substep; "
                                                     "EMA 0.95 / 0.8, band = min-max over seeds")
        for ext in ("png", "pdf"):
            fig.savefig(out_dir / f"{name}.{ext}", dpi=120)
        plt.close(fig)


def difficulty_lines(calibration: Path, backends: list[str]) -> list[str]:
    """The declared worth-learning check per engine, from the stored calibrations."""
    lines = []
    for backend in backends:
        path = calibration / f"{backend}-descent_difficulty.csv"
        if path.exists():
            row = pd.read_csv(path).iloc[0]
            lines.append(f"- {backend}: **{row['worth learning'].split(' ')[0]}**: fixed postures' peaks span "
                         f"{row['spread over postures']:.2f} rad/s; the best is {row['best below flat']:.0%} below flat "
                         f"flippers; the scripted rule {row['scripted rule']} rad/s")
        else:
            lines.append(f"- {backend}: not calibrated (`stairbench calibrate --backend {backend} --task descent`)")
    return lines


DEPENDS = "depends on the engine"


def section_of(claims: pd.DataFrame) -> dict[str, list[str]]:
    """Claim keys by what they show at each engine's most runs, for the short summary; a claim whose
    verdict depends on the engine says which engines give which."""
    most = claims[claims.seeds == claims.groupby("backend").seeds.transform("max")]
    out: dict[str, list[str]] = {}
    for key, g in most.groupby("claim", sort=False):
        measured = g[g.evaluable]
        verdicts = sorted(set(measured.verdict))
        if len(verdicts) > 1:
            where = "; ".join(f"{v} in {', '.join(sorted(measured[measured.verdict == v].backend))}" for v in verdicts)
            out.setdefault(DEPENDS, []).append(f"{key}: {where}")
        else:
            out.setdefault(verdicts[0] if verdicts else "not measured", []).append(key)
    return out


def summary_lines(claims: pd.DataFrame) -> list[str]:
    """The short summary: one item per verdict, its claim keys wrapped whole; each claim that
    depends on the engine on a line of its own, saying where it gives what."""
    lines = []
    for kind, keys in section_of(claims).items():
        if kind == DEPENDS:
            lines += [f"- {kind} ({len(keys)}):"] + [f"  - {key}" for key in keys]
        else:
            lines.append("\n".join(textwrap.wrap(f"- {kind} ({len(keys)}): {', '.join(keys)}", 190,
                                                 subsequent_indent="  ", break_on_hyphens=False)))
    return lines

