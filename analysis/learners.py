"""Learners side by side: the final test return per run, its IQM and mean, the probability of
improvement over PPO, the headline, and Fig. 5 with a line per learner.

The run is the unit, as everywhere: each run gives one number, its final test R(tau) of Eq. 4 (the
mean over the Table I staircases at its last test round), and intervals are 95% percentile
bootstraps over runs.  Every learner's test rounds fall on the same time steps (the protocol's),
so Fig. 5b is drawn against time steps here.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import seaborn as sns

from stairbench.analysis.claims import RETURN, final_test
from stairbench.analysis.curves import EMA_LEARN, EMA_TEST, band, condition_rows, ema
from stairbench.analysis.figures import REWARD_LINES, use_theme
from stairbench.benchmark.stats import iqm_ci, mean_ci, probability_of_improvement

HEADLINE = 0.9  # the paper's target for the final test return
PAPER_SEEDS = 3


def finals(frames: dict[str, pd.DataFrame], backend: str, reward: str, metric: str = RETURN) -> dict[str, np.ndarray]:
    """Each configuration's per-run final test ``metric`` of ``reward`` without noise, seed by
    seed, where it has runs."""
    out = {}
    for config, df in frames.items():
        sub = df[df.backend == backend]
        try:
            out[config] = final_test(sub, reward, "none", metric)
        except ValueError:  # no runs of this reward in this engine
            continue
    return out


def aggregates(frames: dict[str, pd.DataFrame], learners: dict[str, str]) -> pd.DataFrame:
    """IQM and mean of the final test R(tau), per engine, reward and learner, with the runs."""
    rows = []
    for backend in engines(frames):
        for reward, _, _ in REWARD_LINES:
            for config, values in finals(frames, backend, reward).items():
                (iqm, ilo, ihi), (mean, mlo, mhi) = iqm_ci(values), mean_ci(values)
                rows.append(
                    {
                        "backend": backend,
                        "reward": reward,
                        "learner": learners[config],
                        "configuration": config,
                        "runs": len(values),
                        "IQM": iqm,
                        "IQM_lo": ilo,
                        "IQM_hi": ihi,
                        "mean": mean,
                        "mean_lo": mlo,
                        "mean_hi": mhi,
                    }
                )
    return pd.DataFrame(rows)


def improvement(frames: dict[str, pd.DataFrame], learners: dict[str, str], reference: str) -> pd.DataFrame:
    """P(a run of learner X ends with a higher final test R(tau) than a run of the reference), per
    engine and reward: rliable's probability of improvement, over every pair of runs."""
    rows = []
    for backend in engines(frames):
        for reward, _, _ in REWARD_LINES:
            values = finals(frames, backend, reward)
            if reference not in values:
                continue
            for config, x in values.items():
                if config == reference:
                    continue
                p, lo, hi = probability_of_improvement(x, values[reference])
                rows.append(
                    {
                        "backend": backend,
                        "reward": reward,
                        "X": config,
                        "learner": learners[config],
                        "Y": reference,
                        "runs": f"{len(x)} vs {len(values[reference])}",
                        "P(X > Y)": p,
                        "lo": lo,
                        "hi": hi,
                    }
                )
    return pd.DataFrame(rows)


def headline(frames: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Per engine and configuration: how many runs of the default reward reach the final test
    return target, among seeds 0-2 (the paper's protocol) and among all; the return is the one
    REPORT.md's PPO headline reads (the default reward's own, R(tau) itself)."""
    rows = []
    for backend in engines(frames):
        for config, values in finals(frames, backend, "default", "return").items():
            seeds = sorted(
                frames[config][
                    (frames[config].backend == backend)
                    & (frames[config].reward == "default")
                    & (frames[config].noise == "none")
                ].seed.unique()
            )
            first = values[: min(PAPER_SEEDS, len(values))]
            reached = int((first >= HEADLINE).sum())
            rows.append(
                {
                    "backend": backend,
                    "configuration": config,
                    "seeds 0-2 reaching 0.9": f"{reached} of {len(first)}",
                    "headline (2 of 3)": "holds" if reached >= 2 else "does not hold",
                    "all seeds reaching 0.9": f"{int((values >= HEADLINE).sum())} of {len(seeds)}",
                    "mean final test return": "{:.3f} [{:.3f}, {:.3f}]".format(*mean_ci(values)),
                }
            )
    return pd.DataFrame(rows)


def engines(frames: dict[str, pd.DataFrame]) -> list[str]:
    from stairbench.analysis.verdicts import ENGINE_ORDER

    found = set().union(*(df.backend.unique() for df in frames.values()))
    return sorted(found, key=lambda b: (ENGINE_ORDER.index(b) if b in ENGINE_ORDER else len(ENGINE_ORDER), b))


def test_band(df: pd.DataFrame) -> pd.DataFrame:
    """Fig. 5b's curve against time steps: each round's Table I mean, EMA 0.8 per seed, mean and
    min-max over seeds (every learner's rounds fall on the same time steps)."""
    rows = df[(df.phase == "test") & (df.metric == RETURN)]
    rounds = rows.groupby(["seed", "episode", "timestep"], as_index=False).value.mean()
    series = [g.sort_values("episode") for _, g in rounds.groupby("seed")]
    if not series:
        return pd.DataFrame(columns=["x", "mean", "min", "max"])
    n = min(len(s) for s in series)
    stack = np.stack([ema(s.value.values[:n], EMA_TEST) for s in series])
    return pd.DataFrame(
        {"x": series[0].timestep.values[:n], "mean": stack.mean(0), "min": stack.min(0), "max": stack.max(0)}
    )


def overlay(frames: dict[str, pd.DataFrame], path: Path) -> None:
    """Fig. 5 with a line per learner: learning R(tau) by episode (EMA 0.95) and test R(tau) by
    time step (EMA 0.8), one row per engine and reward pair of panels."""
    backends = engines(frames)
    use_theme()
    fig, axes = plt.subplots(
        len(backends),
        2 * len(REWARD_LINES),
        figsize=(4 * len(REWARD_LINES) * 2 / 1.5, 2.8 * len(backends)),
        squeeze=False,
        sharey=True,
    )
    palette = sns.color_palette("deep", len(frames))
    for row, backend in enumerate(backends):
        for col, (reward, noise, label) in enumerate(REWARD_LINES):
            for phase, ax in (("learn", axes[row, 2 * col]), ("test", axes[row, 2 * col + 1])):
                for color, (config, df) in zip(palette, frames.items()):
                    rows = condition_rows(df, backend, reward, noise)
                    curve = band(rows, "learn", RETURN) if phase == "learn" else test_band(rows)
                    if curve.empty:
                        continue
                    ax.plot(curve.x, curve["mean"], color=color, label=config)
                    ax.fill_between(curve.x, curve["min"], curve["max"], color=color, alpha=0.15)
                ax.set_title(f"{backend}, {label}: {'(a) learning' if phase == 'learn' else '(b) testing'}", fontsize=8)
                ax.set_xlabel("episode" if phase == "learn" else "time step")
                if ax.get_legend_handles_labels()[0]:
                    ax.legend(loc="lower right", fontsize=6)
        axes[row, 0].set_ylabel("R(tau), Eq. 4")
    fig.suptitle(f"Fig. 5 per learner (EMA {EMA_LEARN} learning, {EMA_TEST} testing; band = min-max over seeds)")
    fig.tight_layout()
    for ext in ("png", "pdf"):
        fig.savefig(path.with_suffix(f".{ext}"), dpi=110)
    plt.close(fig)


def compare_learners(
    frames: dict[str, pd.DataFrame],
    learners: dict[str, str],
    tables: Path,
    figures: Path | None,
    evaluations: dict[str, pd.DataFrame] | None = None,
) -> dict[str, pd.DataFrame]:
    """The learner tables (written to ``tables/learners_*.csv``) and ``figures/fig5_learners.png``;
    the first configuration of ``frames`` is the reference of the probability of improvement.
    ``evaluations``: each configuration's final policies' rows, for the side-by-side table."""
    reference = next(iter(frames))
    out = {
        "aggregates": aggregates(frames, learners),
        "improvement": improvement(frames, learners, reference),
        "headline": headline(frames),
    }
    if evaluations is not None:
        out["table"] = learner_table(frames, learners, evaluations, reference)
    for key, table in out.items():
        table.to_csv(tables / f"learners_{key}.csv", index=False)
    if figures:
        overlay(frames, figures / "fig5_learners.png")
    return out


def configuration_label(config: str, learner: str) -> str:
    """What a configuration is: the paper's PPO, a library's defaults, or a tuned one."""
    from stairbench.benchmark.learners import LEARNERS

    if config == "ppo2":
        return "the paper's PPO (ppo2)"
    if config.endswith("-tuned"):
        return "tuned (stairbench tune)"
    registered = LEARNERS[learner].configs if learner in LEARNERS else {}
    if config in registered or config.removeprefix(f"{learner}-") in registered:  # sac, or ppo-sb3 for sb3
        return "the library's defaults"
    return config


def held_out_success(evaluations: pd.DataFrame, backend: str, reward: str, test_backend: str) -> np.ndarray:
    """Per run trained in ``backend`` on ``reward`` without noise: its success rate on the held-out grid
    in ``test_backend``."""
    sel = evaluations[
        (evaluations.backend == backend)
        & (evaluations.reward == reward)
        & (evaluations.noise == "none")
        & (evaluations.test_backend == test_backend)
        & (evaluations.set == "held-out")
        & (evaluations.metric == "success")
    ]
    return sel.groupby("seed").value.mean().values


def cell(values: np.ndarray, stat=mean_ci) -> str:
    """``stat`` over runs as "m [lo, hi]" (:func:`stairbench.analysis.transfer.cell`), or "–" for none."""
    from stairbench.analysis.transfer import cell as interval

    return interval(*stat(np.asarray(values, dtype=float))) if len(values) else "–"


def learner_table(
    frames: dict[str, pd.DataFrame], learners: dict[str, str], evaluations: dict[str, pd.DataFrame], reference: str
) -> pd.DataFrame:
    """Per configuration, engine and reward without noise, side by side: the final Table I success and
    test R(tau) (the last test round), the IQM of that R(tau), held-out success in the training engine
    and in each other engine (each run's final policy), and P(X > ``reference``) of the final test
    R(tau); every figure over runs, 95% bootstrap intervals."""
    rows = []
    for backend in engines(frames):
        for reward, _, _ in REWARD_LINES:
            returns = finals(frames, backend, reward)
            for config, values in returns.items():
                learner = learners[config]
                success = finals({config: frames[config]}, backend, reward, "success").get(config, np.array([]))
                evals = evaluations.get(config)
                row = {
                    "configuration": config,
                    "what it is": configuration_label(config, learner),
                    "learner": learner,
                    "backend": backend,
                    "reward": reward,
                    "runs": len(values),
                    "Table I success": cell(success),
                    "test R(tau)": cell(values),
                    "IQM R(tau)": cell(values, iqm_ci),
                }
                tests = sorted(set(evals.test_backend)) if evals is not None and len(evals) else []
                row["held-out success, own engine"] = (
                    cell(held_out_success(evals, backend, reward, backend)) if backend in tests else "–"
                )
                row["held-out success elsewhere"] = (
                    "; ".join(f"{t} {cell(held_out_success(evals, backend, reward, t))}" for t in tests if t != backend)
                    or "–"
                )
                if config != reference and reference in returns:
                    p, lo, hi = probability_of_improvement(values, returns[reference])
                    row[f"P(X > {reference})"] = f"{p:.2f} [{lo:.2f}, {hi:.2f}]"
                else:
                    row[f"P(X > {reference})"] = "–"
                rows.append(row)
    return pd.DataFrame(rows)
