"""Descent, the follow-up's task: the paper's tables, figures and claims asked again of it, the
follow-up's own claim, the pitch rate, the headline, generalisation and transfer.

Everything goes under ``<out>/descent/`` and reads the tree's ``descent/`` runs only; REPORT.md
gets a short section and ``descent/REPORT.md`` the whole of it.  What is asked, and with which
margins, was declared before the runs in docs/descent-preregistration.md:

* the paper's claims, with the same verdicts, readings and margins, marked as asked of descent;
* a claim about the course of learning is **uninformative** in an engine whose untrained policy
  already returns at least ``UNINFORMATIVE_AT`` (the mean R(tau) of each run's first
  ``START_EPISODES`` learning episodes, over every run of the engine): learning has no distance
  to gain there;
* the follow-up's claim, ``pitch-rate-lowers-peak``;
* the headline: whether the learned policies' peak pitch rate on the held-out grid is below the
  best fixed posture's and flat flippers' (``headline_claims``).

The run (seed) is the unit of every interval, as in ascent.
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from stairbench.analysis.claims import INF, NEGATIVE, RETURN, Claim, at_least, combined, directional, final_test
from stairbench.analysis.figures import REWARD_LINES, draw
from stairbench.analysis.generalisation import summarise
from stairbench.analysis.pipeline import (
    Analysed,
    TaskAnalysis,
    TaskReport,
    claims_at_every_level,
    details,
    md,
    problems_lines,
    transfer_default,
    transfer_lines,
    was_drawn,
)
from stairbench.analysis.verdicts import LEGEND, summary_lines
from stairbench.backends.base import IMU_PERIOD
from stairbench.benchmark.stats import mean_ci, stratified_diff_ci
from stairbench.benchmark.tasks import calibration_stem
from stairbench.core.robots import DEFAULT_ROBOT_NAME

TASK = "descent"
IMU_SAMPLES = f"the IMU's {1 / IMU_PERIOD:.0f} Hz samples"  # what every peak is read from
START_EPISODES = 20
UNINFORMATIVE_AT = 0.95
SAME_RETURN_MARGIN = 0.05  # ascent's margin for "the same return"
HEADLINE_RETURN = 0.9
# the paper's claims about how learning proceeds: they need a distance left to learn
LEARNING_COURSE = (
    "convergence-175",
    "convergence-175-steps",
    "return-0.5-to-1",
    "max-band-1-by-100",
    "test-return-rises",
    "high-noise-slower",
    "low-medium-noise-alike",
)
PEAK = "peak_pitch_rate"
# descent's generalisation and transfer: its own measure beside success and R(tau)
TRANSFER_MEASURES = {"success": "success rate", "progress": "mean R(tau)", PEAK: "mean peak pitch rate [rad/s]"}
FIGURES = {
    "fig_pitch_rate": (PEAK, "peak |pitch rate| [rad/s]"),
    "fig_vertical_accel": ("peak_vertical_accel", "peak vertical accel. [m/s^2]"),
}


def c_pitch_rate_lowers_peak(df):
    """Per run: the mean over Table I of its last test round's peak pitch rate, and of its R(tau).
    pitch-rate minus default: the peak below 0, and R(tau) not below -SAME_RETURN_MARGIN."""
    peak = stratified_diff_ci([final_test(df, "pitch-rate", "none", PEAK)], [final_test(df, "default", "none", PEAK)])
    ret = stratified_diff_ci(
        [final_test(df, "pitch-rate", "none", RETURN)], [final_test(df, "default", "none", RETURN)]
    )
    verdict = combined(directional(peak[1], peak[2], -1), at_least(ret[1], ret[2], -SAME_RETURN_MARGIN))
    detail = (
        f"final test peak pitch rate, pitch-rate minus default {peak[0]:+.3f} [{peak[1]:+.3f}, {peak[2]:+.3f}] "
        f"rad/s (< 0); R(tau) {ret[0]:+.3f} [{ret[1]:+.3f}, {ret[2]:+.3f}] (>= -{SAME_RETURN_MARGIN})"
    )
    return (*peak, verdict, detail, NEGATIVE, [(*peak, NEGATIVE), (*ret, (-SAME_RETURN_MARGIN, INF))])


FOLLOW_UP = Claim(
    "pitch-rate-lowers-peak",
    "The follow-up's claim: against the default reward, pitch-rate lowers the peak pitch rate on "
    "Table I without losing R(tau).",
    "follow-up, IEEE RAM 2021",
    f"peak pitch rate, {IMU_SAMPLES}; R(tau), Eq. 4",
    c_pitch_rate_lowers_peak,
)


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
        reason = (
            f"uninformative: the untrained policy already returns {row.untrained:.3f} [{row.lo:.3f}, {row.hi:.3f}] "
            f"(first {START_EPISODES} learning episodes, {row.runs} runs), >= {UNINFORMATIVE_AT}; "
        )
        claims.loc[hit, "detail"] = reason + claims.loc[hit, "detail"].astype(str)
        claims.loc[hit, ["verdict", "runs_needed", "would_be"]] = ["uninformative", "", ""]
    return claims


def descent_claims(df: pd.DataFrame, config: str, claims_at_every_level) -> pd.DataFrame:
    """The paper's claims and the follow-up's, asked of descent at every level of runs, marked."""
    from stairbench.analysis.claims import CLAIMS

    claims = claims_at_every_level(df, config, [*CLAIMS, FOLLOW_UP])
    claims = mark_uninformative(claims, untrained_return(df))
    paper = claims.claim != FOLLOW_UP.key
    claims.loc[paper, "text"] = "Asked of descent: " + claims.loc[paper, "text"]
    return claims.assign(task=TASK, source=np.where(paper, "paper, asked of descent", "follow-up"))


def final_policies(evaluations: pd.DataFrame, staircases: str = "table1") -> pd.DataFrame:
    """Per run: the final policy on one staircase set (``table1`` or ``held-out``) in its own engine,
    each metric's mean over the set (the evaluation, not the learning's test rounds: the same
    deterministic policy)."""
    own = evaluations[(evaluations.test_backend == evaluations.backend) & (evaluations.set == staircases)]
    return own.groupby(["backend", "reward", "noise", "seed", "metric"]).value.mean().unstack("metric").reset_index()


def interval_text(values) -> str:
    m, lo, hi = mean_ci(np.asarray(values, dtype=float))
    return f"{m:.2f} [{lo:.2f}, {hi:.2f}] (n={len(values)})"


LEARNED = ("default", "pitch-rate", "shock")  # the rewards whose final policies the headline sets beside the postures
POSTURES_SHOWN = ("flat", "scripted", "best")


def reference_peaks(calibration: Path, backend: str, robot: str = DEFAULT_ROBOT_NAME) -> dict[str, pd.Series] | None:
    """Flat flippers', the scripted rule's and the declared best fixed posture's peak pitch rate per
    held-out staircase (index = staircase), from ``stairbench calibrate --task descent``, where it
    is stored; the best posture is chosen on the tuning staircases (``descent_calibration.best_posture``)."""
    from stairbench.benchmark.tasks import descent_calibration as dc

    stem = calibration_stem(backend, TASK, robot)
    rows_path, postures_path = calibration / f"{stem}.csv", calibration / f"{stem}_postures.csv"
    if not (rows_path.exists() and postures_path.exists()):
        return None
    rows = pd.read_csv(rows_path)
    peaks = rows[(rows.metric == PEAK) & (rows.stair == "held-out")]
    postures = pd.read_csv(postures_path)
    series = {probe: peaks[peaks.probe == probe].set_index("episode").value for probe in ("flat", "scripted")}
    if "tuning peak" in postures:  # a calibration without the tuning staircases has no best posture
        best = int(dc.best_posture(postures).name)
        grid = peaks[peaks.probe == "postures"]
        n = len(grid) // len(postures)
        best_rows = grid[grid.episode // n == best]
        series["best"] = pd.Series(best_rows.value.values, index=best_rows.episode.values % n)
    return series


def headline_claims(evaluations: pd.DataFrame, calibration: Path, robot: str = DEFAULT_ROBOT_NAME) -> pd.DataFrame:
    """``learned-below-best-posture-<reward>`` and ``learned-below-flat-<reward>`` per engine: per
    run, the final policy's mean peak pitch rate over the held-out grid minus the posture's mean
    over the same staircases (the posture's is one number: deterministic, and measured once); holds
    when the 95% bootstrap interval over runs lies below 0, contradicted above 0, inconclusive
    otherwise (docs/descent-preregistration.md)."""
    own = evaluations[
        (evaluations.test_backend == evaluations.backend)
        & (evaluations.set == "held-out")
        & (evaluations.metric == PEAK)
    ]
    rows = []
    for backend, g in own.groupby("backend"):
        refs = reference_peaks(calibration, backend, robot)
        if refs is None:
            continue
        index = sorted(g.stair.unique(), key=lambda name: int(name[1:]))
        staircases = [int(name[1:]) for name in index]
        for posture in [p for p in ("best", "flat") if p in refs and set(staircases) <= set(refs[p].index)]:
            ref = float(refs[posture].loc[staircases].mean())
            for reward in LEARNED:
                per_run = g[(g.reward == reward) & (g.noise == "none")].groupby("seed").value.mean().values
                if not len(per_run):
                    continue
                m, lo, hi = mean_ci(per_run - ref)
                verdict = "holds" if hi < 0 else "contradicted" if lo > 0 else "inconclusive"
                key = "best-posture" if posture == "best" else posture  # the declared names
                rows.append(
                    {
                        "backend": backend,
                        "claim": f"learned-below-{key}-{reward}",
                        "reward": reward,
                        "posture": posture,
                        "runs": len(per_run),
                        "posture peak": ref,
                        "value": m,
                        "ci_low": lo,
                        "ci_high": hi,
                        "verdict": verdict,
                        "detail": f"{reward} policies' held-out peak minus the {posture} posture's "
                        f"{m:+.3f} [{lo:+.3f}, {hi:+.3f}] rad/s (< 0)",
                    }
                )
    return pd.DataFrame(rows)


def fixed_postures(calibration: Path, backend: str, robot: str = DEFAULT_ROBOT_NAME) -> dict[str, str]:
    """Flat flippers, the scripted rule and the best fixed posture (chosen on the tuning staircases) on
    Table I and the held-out grid, from the stored ``<backend>-descent[-<robot>]_difficulty.csv``."""
    path = calibration / f"{calibration_stem(backend, TASK, robot)}_difficulty.csv"
    shown = {f"{p} {s}": "not calibrated" for p in POSTURES_SHOWN for s in ("table1", "held-out")}
    if not path.exists():
        return shown
    row = pd.read_csv(path).iloc[0]
    return {key: str(row[key]) if key in row else "not calibrated" for key in shown}


def headline(
    df: pd.DataFrame, evaluations: pd.DataFrame, calibration: Path, robot: str = DEFAULT_ROBOT_NAME
) -> pd.DataFrame:
    """Per engine: how many default-reward runs end (last test round) at R(tau) >= 0.9 with no
    tip-over, at seeds 0-2 and over every seed; the final default, pitch-rate and shock policies'
    peak pitch rate on Table I and the held-out grid (mean over each run's staircases, interval over
    runs), beside flat flippers, the scripted rule and the best fixed posture."""
    tests = df[(df.phase == "test") & (df.reward == "default") & (df.noise == "none")]
    last = tests[tests.episode == tests.groupby(["backend", "seed"]).episode.transform("max")]
    per_run = last.pivot_table(index=["backend", "seed"], columns="metric", values="value", aggfunc="mean")
    finals = {s: final_policies(evaluations, s) for s in ("table1", "held-out")}
    out = []
    for backend, g in per_run.groupby(level="backend"):
        ok = (g[RETURN] >= HEADLINE_RETURN) & (g.get("tipped_over", 0) == 0)
        first = ok[g.index.get_level_values("seed") < 3]
        row = {
            "backend": backend,
            "seeds 0-2": f"{int(first.sum())} of {len(first)}",
            "verdict (2 of 3)": "holds" if first.sum() >= 2 else "does not hold",
            "all seeds": f"{int(ok.sum())} of {len(ok)}",
        }
        for reward in LEARNED:
            for staircases, own in finals.items():
                mine = own[(own.backend == backend) & (own.reward == reward) & (own.noise == "none")]
                peaks = mine[PEAK].dropna().values if PEAK in mine else []
                row[f"{reward} {staircases}"] = interval_text(peaks) if len(peaks) else "no runs"
        row.update(fixed_postures(calibration, backend, robot))
        out.append(row)
    return pd.DataFrame(out)


def headline_lines(head: pd.DataFrame, beats: pd.DataFrame) -> list[str]:
    """Three lines per engine: the default reward's headline, the held-out peaks of the learned policies
    beside the fixed ones, and whether learning beats the best fixed posture and flat flippers."""
    from stairbench.analysis.verdicts import SYMBOLS

    lines = []
    for r in head.to_dict(orient="records"):
        b = r["backend"]
        lines += [
            f"- {b}: the default reward's final test R(tau) >= 0.9 with no tip-over in {r['seeds 0-2']} of "
            f"seeds 0-2 -> **{r['verdict (2 of 3)']}** (all seeds: {r['all seeds']}); peak pitch rate on the "
            "held-out grid [rad/s]:",
            "  " + ", ".join(f"{reward} policies {r[f'{reward} held-out']}" for reward in LEARNED),
            "  "
            + ", ".join(
                f"{name} {r[f'{p} held-out']}"
                for p, name in (
                    ("flat", "flat flippers"),
                    ("scripted", "the scripted rule"),
                    ("best", "the best fixed posture"),
                )
            ),
        ]
        mine = beats[beats.backend == b] if len(beats) else beats
        postures = [p for p in ("best", "flat") if len(mine) and (mine.posture == p).any()]
        for posture in postures:  # a line each: both on one would not fit a screen
            lines.append(
                f"  learned policies below {'the best fixed posture' if posture == 'best' else 'flat flippers'}: "
                + ", ".join(
                    f"{c.reward} {SYMBOLS[c.verdict]} {c.value:+.2f} [{c.ci_low:+.2f}, {c.ci_high:+.2f}]"
                    for c in mine[mine.posture == posture].itertuples()
                )
            )
    return lines


def write_descent_figures(df: pd.DataFrame, out_dir: Path) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    import matplotlib.pyplot as plt

    for name, (metric, ylabel) in FIGURES.items():
        fig = draw(
            df,
            metric,
            REWARD_LINES,
            ylabel,
            f"Descent: each episode's {ylabel}, {IMU_SAMPLES}; EMA 0.95 / 0.8, band = min-max over seeds",
        )
        for ext in ("png", "pdf"):
            fig.savefig(out_dir / f"{name}.{ext}", dpi=120)
        plt.close(fig)


def write_every_figure(df: pd.DataFrame, out_dir: Path) -> None:
    """The paper's figures of the descent runs, and descent's own."""
    from stairbench.analysis.figures import write_figures

    write_figures(df, out_dir)
    write_descent_figures(df, out_dir)


def difficulty_lines(calibration: Path, backends: list[str], robot: str = DEFAULT_ROBOT_NAME) -> list[str]:
    """The declared worth-learning check per engine, from the stored calibrations."""
    lines = []
    for backend in backends:
        path = calibration / f"{calibration_stem(backend, TASK, robot)}_difficulty.csv"
        row = pd.read_csv(path).iloc[0] if path.exists() else None
        if row is not None and "lowest below flat" not in row:
            lines.append(
                f"- {backend}: calibrated for v0 only (`stairbench calibrate --backend {backend} --task descent`)"
            )
        elif row is not None:
            lines.append(
                f"- {backend}: **{row['worth learning'].split(' ')[0]}**: fixed postures' peaks on Table I span "
                f"{row['spread over postures']:.2f} rad/s; the lowest is {row['lowest below flat']:.0%} below "
                f"flat flippers'; the best posture, chosen on the tuning staircases, "
                f"{row.get('best posture', 'unknown')}"
            )
        else:
            lines.append(f"- {backend}: not calibrated (`stairbench calibrate --backend {backend} --task descent`)")
    return lines


@dataclass(frozen=True)
class Products:
    """Descent's own products, beyond every task's: the headline and the untrained policy's R(tau)."""

    head: pd.DataFrame
    beats: pd.DataFrame
    untrained: pd.DataFrame


def extras(a: Analysed, _worker) -> Products:
    """The headline (learned policies against fixed postures) and its claims."""
    head = headline(a.df, a.evaluations, a.calibration, a.robot)
    head.to_csv(a.where / "tables" / "headline.csv", index=False)
    beats = headline_claims(a.evaluations, a.calibration, a.robot)
    beats.to_csv(a.where / "tables" / "headline_claims.csv", index=False)
    return Products(head, beats, untrained_return(a.df))


def claims(df: pd.DataFrame, config: str) -> pd.DataFrame:
    """The paper's claims and the follow-up's, asked of descent at every level of runs, marked."""
    return descent_claims(df, config, claims_at_every_level)


def report(a: Analysed, p: Products) -> TaskReport:
    """descent/REPORT.md, and its short section of the main REPORT.md."""
    df, ms, name, drawn, claims, grid = a.df, a.ms, a.name, a.drawn, a.claims, a.grid
    robot = "" if a.robot == DEFAULT_ROBOT_NAME else f", robot {a.robot}"
    seeds = ", ".join(f"{b} {n}" for b, n in (df.groupby("backend").seed.max() + 1).items())
    commits = sorted({f"{m.get('git_commit', 'unknown')[:10]}{' (dirty)' if m.get('git_dirty') else ''}" for m in ms})
    intro = [
        textwrap.fill(
            f"{len(ms)} completed descent runs of `{name}` (seeds per condition: {seeds}), made at "
            f"commit {', '.join(commits)}; the paper's claims asked of descent, and the follow-up's, "
            "are not the paper's.",
            190,
            break_on_hyphens=False,
        )
    ]
    if a.problems:
        intro.append(f"**Incomplete: {len(a.problems)} runs of the descent grid are missing, failed or damaged.**")
    heads = headline_lines(p.head, p.beats)
    summary = ["Each claim asked of descent, at each engine's most runs:", ""]
    summary += summary_lines(claims)
    untrained_text = ", ".join(
        f"{r.backend} {r.untrained:.3f} [{r.lo:.3f}, {r.hi:.3f}]" for r in p.untrained.itertuples()
    )
    whole = [f"# stairbench report: descent{robot}", "", *problems_lines(a.problems), *intro, ""]
    whole += ["## Is descent worth learning? (declared before its runs in docs/descent-preregistration.md)", ""]
    whole += [*difficulty_lines(a.calibration, a.backends, a.robot), ""]
    whole += [
        "## Headline: does learning beat a fixed posture?",
        "",
        *heads,
        "",
        md(p.head, index=False),
        "",
        md(p.beats, index=False) if len(p.beats) else "",
        "",
    ]
    whole += [
        "## The claims asked of descent",
        "",
        LEGEND + "; ○: the quantity has no spread over the runs, or the untrained policy already returns about 1.",
        "",
        md(grid, index=False),
        "",
        f"The untrained policy's R(tau), first {START_EPISODES} learning episodes, mean over runs: {untrained_text}.",
        "",
    ]
    whole += [
        f"![{caption}](figures/{n}.png)"
        for n, caption in (
            ("fig_pitch_rate", "peak pitch rate"),
            ("fig_vertical_accel", "peak vertical acceleration"),
            ("fig5_return", "R(tau)"),
            ("fig5_shaped_return", "shaped return"),
            ("fig6_instability", "I at G"),
            ("fig6_instability_chassis", "I at O"),
            ("fig7_projection", "P/P_max"),
            ("fig8_return_noise", "R(tau) under noise"),
            ("transfer", "transfer"),
        )
        if was_drawn(drawn, n)
    ] + [""]
    whole += [
        "## Tables II and III, descended",
        "",
        "Under each reading, as in ascent (REPORT.md); the paper measured ascent only, so nothing is beside them.",
        "",
    ]
    whole += [
        line
        for backend in a.backends
        for phase, n in (("learning", 2), ("testing", 3))
        for line in (f"**{backend}, {phase}**", "", md(a.tables[f"table{n}_{phase}_{backend}"], index=False), "")
    ]
    whole += [
        "## Generalisation and transfer",
        "",
        md(summarise(a.general, {PEAK: "mean peak pitch rate"}).reset_index(), index=False)
        if len(a.general)
        else "no policies",
        "",
        transfer_lines(a.lost, TRANSFER_MEASURES),
        "",
        transfer_default(a.transfer, TRANSFER_MEASURES),
        "",
    ]
    whole += [
        "## Every claim at each engine's most runs",
        "",
        md(
            claims[claims.seeds == claims.groupby("backend").seeds.transform("max")][
                ["backend", "text", "reading", "runs", "value", "ci_low", "ci_high", "verdict", "runs_needed", "detail"]
            ],
            index=False,
        ),
        "",
    ]
    lines = [f"## Descent: the follow-up's task{robot}", "", *intro, "", *heads, "", *summary, ""]
    lines += details(
        "The descent verdict grid (the task as a dimension of the claims)", [LEGEND + ".", "", md(grid, index=False)]
    )
    lines += [
        f"Its tables, figures (the pitch rate among them) and transfer: [{a.link}/REPORT.md]({a.link}/REPORT.md).",
        "",
    ]
    return TaskReport(whole, lines)


ANALYSIS = TaskAnalysis(
    figures=write_every_figure,
    claims=claims,
    report=report,
    extras=extras,
    measures=(PEAK,),
    transfer=TRANSFER_MEASURES,
)
