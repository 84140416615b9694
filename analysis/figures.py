"""Figures 5-8: learning and testing panels, engines side by side, mean line and min-max band."""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import seaborn as sns

from stairbench.analysis.curves import band, condition_rows

REWARD_LINES = [("default", "none", "default"), ("nesm", "none", "NESM"), ("sp", "none", "SP")]
NOISE_LINES = [("default", n, n) for n in ("none", "low", "medium", "high")]
FIGURES = {
    # the paper's R(tau) is Eq. 4's distance return, on one 0-1 scale for every reward
    "fig5_return": ("progress", REWARD_LINES, "cumulative reward R(tau), Eq. 4"),
    # the return each policy was trained on: progress plus its reward's penalty terms
    "fig5_shaped_return": ("return", REWARD_LINES, "shaped return (all reward terms)"),
    "fig6_instability": ("instability", REWARD_LINES, "instability I at the centroid G [m]"),
    "fig6_instability_chassis": ("instability_chassis", REWARD_LINES, "instability I at the chassis origin [m]"),
    "fig7_projection": ("projection", REWARD_LINES, "projection P/P_max"),
    "fig8_return_noise": ("progress", NOISE_LINES, "cumulative reward R(tau), Eq. 4"),
}


def use_theme() -> None:
    """The style of every figure here; the figures that do not set it read it from the process."""
    sns.set_theme(style="whitegrid", context="paper")


class FigureWorker:
    """A process of its own that draws figures, in the order they are given, while this one
    computes the claims on the other core: drawing is most of an analysis' time.  ``wait()``
    returns once every figure is written, and raises a drawing's error.  The process is spawned,
    not forked: pyarrow's and BLAS's threads make a forked copy of this process unsafe."""

    def __init__(self) -> None:
        self._pool = ProcessPoolExecutor(1, mp_context=get_context("spawn"))
        self._drawings: list[Future] = []

    def draw(self, figure: Callable[..., object], *args) -> None:
        self._drawings.append(self._pool.submit(figure, *args))

    def wait(self) -> None:
        try:
            for drawing in self._drawings:
                drawing.result()
        finally:
            self._pool.shutdown()


def with_other_conditions(df: pd.DataFrame, lines):
    """The paper's lines of a figure, then any other reward (no noise) or noise level (default
    reward) the rows hold, so that a plugin's condition is drawn beside the paper's."""
    present = set(df[["reward", "noise"]].drop_duplicates().itertuples(index=False, name=None))
    known = {(r, n) for r, n, _ in lines}
    if all(n == "none" for _, n, _ in lines):
        extra = sorted((r, n) for r, n in present if n == "none" and (r, n) not in known)
    else:
        extra = sorted((r, n) for r, n in present if r == "default" and (r, n) not in known)
    return list(lines) + [(r, n, f"{r}-{n}") for r, n in extra]


def draw(df: pd.DataFrame, metric: str, lines, ylabel: str, title: str):
    backends = sorted(df.backend.unique())
    lines = with_other_conditions(df, lines)
    use_theme()
    fig, axes = plt.subplots(len(backends), 2, figsize=(10, 3.2 * len(backends)), squeeze=False)
    palette = sns.color_palette("deep", len(lines))
    for row, backend in enumerate(backends):
        for col, phase in enumerate(("learn", "test")):
            ax = axes[row, col]
            for color, (reward, noise, label) in zip(palette, lines):
                curve = band(condition_rows(df, backend, reward, noise), phase, metric)
                if curve.empty:
                    continue
                ax.plot(curve.x, curve["mean"], color=color, label=label)
                ax.fill_between(curve.x, curve["min"], curve["max"], color=color, alpha=0.2)
            ax.set_title(f"{backend}: {'(a) learning' if phase == 'learn' else '(b) testing'}")
            ax.set_xlabel("episode" if phase == "learn" else "policy update")
            ax.set_ylabel(ylabel)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(loc="best", fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def write_figures(df: pd.DataFrame, out_dir: Path) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, (metric, lines, ylabel) in FIGURES.items():
        fig = draw(
            df,
            metric,
            lines,
            ylabel,
            f"{name.split('_')[0].replace('fig', 'Fig. ')}: smoothed {ylabel} "
            "(EMA 0.95 learning, 0.8 testing; band = min-max over seeds)",
        )
        for ext in ("png", "pdf"):
            path = out_dir / f"{name}.{ext}"
            fig.savefig(path, dpi=120)
            written.append(path)
        plt.close(fig)
    return written


def configuration_overlay(frames: dict[str, pd.DataFrame], path: Path) -> None:
    """Fig. 5a under every PPO configuration: one row per engine, one panel per reward, one mean
    line and min-max band per configuration (EMA 0.95, R(tau) of Eq. 4)."""
    backends = sorted(set().union(*(df.backend.unique() for df in frames.values())))
    use_theme()
    fig, axes = plt.subplots(
        len(backends), len(REWARD_LINES), figsize=(4 * len(REWARD_LINES), 3 * len(backends)), squeeze=False, sharey=True
    )
    palette = sns.color_palette("deep", len(frames))
    for row, backend in enumerate(backends):
        for col, (reward, noise, label) in enumerate(REWARD_LINES):
            ax = axes[row, col]
            for color, (name, df) in zip(palette, frames.items()):
                curve = band(condition_rows(df, backend, reward, noise), "learn", "progress")
                if curve.empty:
                    continue
                ax.plot(curve.x, curve["mean"], color=color, label=name)
                ax.fill_between(curve.x, curve["min"], curve["max"], color=color, alpha=0.15)
            ax.set_title(f"{backend}: {label}")
            ax.set_xlabel("episode")
            ax.set_ylabel("R(tau), Eq. 4")
            if ax.get_legend_handles_labels()[0]:
                ax.legend(loc="lower right", fontsize=7)
    fig.suptitle("Fig. 5a under each PPO configuration (EMA 0.95; band = min-max over seeds)")
    fig.tight_layout()
    for ext in ("png", "pdf"):
        fig.savefig(path.with_suffix(f".{ext}"), dpi=120)
    plt.close(fig)


VERDICT_COLOURS = {
    "holds": "tab:green",
    "contradicted": "tab:red",
    "inconclusive": "tab:gray",
    "uninformative": "tab:blue",
}


def claims_figure(claims: pd.DataFrame, path: Path) -> None:
    """A forest plot: one small axis per claim (the claims have different units), each engine a row
    on it with its value and 95% interval over runs, coloured by verdict; the region where the claim
    holds is shaded green.  The engines share a claim's axis, so they compare on one scale."""
    backends = sorted(claims.backend.unique())
    keys = list(dict.fromkeys(claims.claim))
    height = (0.16 * len(backends) + 0.42) * len(keys) + 0.8
    fig, axes = plt.subplots(len(keys), 1, figsize=(7.5, height), squeeze=False)
    for ax, key in zip(axes[:, 0], keys):
        rows = claims[claims.claim == key].set_index("backend").loc[backends]
        first = rows.iloc[0]
        values = np.concatenate(
            [rows[["value", "ci_low", "ci_high"]].to_numpy().ravel(), [first.holds_from, first.holds_to, 0.0]]
        )
        finite = values[np.isfinite(values)]
        lo, hi = finite.min(), finite.max()
        pad = 0.15 * (hi - lo or 1.0)
        ax.set_xlim(lo - pad, hi + pad)
        start = first.holds_from if np.isfinite(first.holds_from) else lo - pad
        end = first.holds_to if np.isfinite(first.holds_to) else hi + pad
        ax.axvspan(start, end, color="tab:green", alpha=0.15, lw=0)
        ax.axvline(0.0, color="k", lw=0.5, alpha=0.4)
        for y, row in enumerate(rows.itertuples()):
            colour = VERDICT_COLOURS[row.verdict]
            if np.isfinite(row.value):
                ax.plot([row.ci_low, row.ci_high], [y, y], color=colour, lw=2.5)
                ax.plot(row.value, y, "o", color=colour, ms=5)
        ax.set_ylim(len(backends) - 0.5, -0.5)
        ax.set_yticks(range(len(backends)), [f"{b} ({v})" for b, v in zip(backends, rows.verdict)], fontsize=6)
        ax.tick_params(axis="both", labelsize=6, pad=1, length=2)
        ax.set_title(f"{first.text} [{first.reading}]", fontsize=7, loc="left", pad=2)
    fig.suptitle(
        "The paper's claims: value and 95% interval over runs, per engine; green: where the claim holds",
        fontsize=9,
        y=1 - 0.1 / height,
    )
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.15 / height))  # room at the top for the suptitle
    for ext in ("png", "pdf"):
        fig.savefig(path.with_suffix(f".{ext}"), dpi=120)
    plt.close(fig)
