"""Figures 5-8: learning and testing panels, engines side by side, mean line and min-max band."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402

from analysis.curves import band, condition_rows  # noqa: E402

REWARD_LINES = [("default", "none", "default"), ("nesm", "none", "NESM"), ("sp", "none", "SP")]
NOISE_LINES = [("default", n, n) for n in ("none", "low", "medium", "high")]
FIGURES = {
    "fig5_return": ("return", REWARD_LINES, "cumulative reward R(tau)"),
    # SP's penalty sums to several units per episode here, which hides the distance part of Fig. 5;
    # this companion plots the distance return (Eq. 4) alone, comparable across the three rewards.
    "fig5_progress": ("progress", REWARD_LINES, "distance return (Eq. 4)"),
    "fig6_instability": ("instability", REWARD_LINES, "instability I [m]"),
    "fig7_projection": ("projection", REWARD_LINES, "projection P/P_max"),
    "fig8_return_noise": ("return", NOISE_LINES, "cumulative reward R(tau)"),
}


def draw(df: pd.DataFrame, metric: str, lines, ylabel: str, title: str):
    backends = sorted(df.backend.unique())
    sns.set_theme(style="whitegrid", context="paper")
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
            ax.legend(loc="best", fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def write_figures(df: pd.DataFrame, out_dir: Path) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, (metric, lines, ylabel) in FIGURES.items():
        fig = draw(df, metric, lines, ylabel, f"{name.split('_')[0].replace('fig', 'Fig. ')}: smoothed {ylabel} "
                                              "(EMA 0.95 learning, 0.8 testing; band = min-max over seeds)")
        for ext in ("png", "pdf"):
            path = out_dir / f"{name}.{ext}"
            fig.savefig(path, dpi=120)
            written.append(path)
        plt.close(fig)
    return written
