"""Descent's part of ``stairbench calibrate --task descent``: its probes, and the declared checks
computed from them (docs/descent-preregistration.md).

===================  ===============================================================================
probe, stair         what it runs
===================  ===============================================================================
flat, <Table I>      both flippers held at 0, on each Table I staircase
flat, held-out       the same on the held-out grid
flat, tuning         the same on the tuning staircases 0-99: the quarter rule of both rewards' constants
postures, held-out   the 25 fixed postures on the held-out grid (episode = posture * 16 + staircase)
postures, tuning     the 25 fixed postures on the tuning staircases 0-29 (episode = posture * 30 + seed):
                     the ranking check, and the choice of the best fixed posture
===================  ===============================================================================

Beyond ascent's metrics, each episode records where its pitch-rate peak fell, its peak vertical
acceleration, whether it tipped over, and the tallies the rewards' rules need: the sum over the
episode of ``pitch-rate``'s |Omega| on the incline, and of ``shock``'s squared excess for each
candidate threshold.  Returns under either reward follow from them without another episode:
``return - K * tally - tipped_over`` (the default reward's return is the progress).

Three tables come out, per engine: ``_postures`` (each posture on the tuning staircases, Table I
and the held-out grid), ``_difficulty`` (v0's worth-learning check, judged on Table I, and the
reference policies on Table I and the held-out grid) and ``_rewards`` (each reward's constant by
the quarter rule, and the Spearman rho of its returns against the postures' peaks).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy.stats import spearmanr

from stairbench.benchmark.calibrate import POSTURES, Episode, fixed_posture, posture_angles, posture_episodes
from stairbench.benchmark.stats import mean_ci
from stairbench.core.spec import TABLE_I, RobotSpec, held_out_stairs, table_one
from stairbench.rewards.descent import K_OMEGA, K_SHOCK, OMEGA_0, shock_excess

PEAK = "peak_pitch_rate"
METRICS = (PEAK, "peak_pitch_rate_x", "peak_vertical_accel", "tipped_over")
RULE_SEEDS = range(100)  # flat flippers' staircases for the quarter rule
RANK_SEEDS = range(30)  # the postures' staircases for the ranking check and the best posture
THRESHOLDS = (0.0, 0.5, 1.0, 1.5, 2.0)  # shock's candidate Omega_0, rad/s
QUARTER = 0.25  # flat flippers' summed penalty is this share of the progress return
MAX_RHO = -0.8  # a reward's returns must rank the postures as their peaks do, at least this strongly
# v0's check, declared before any descent training: descent is worth learning in an engine when the
# flipper posture decides its shocks, i.e. both hold on Table I
MIN_SPREAD = 1.0  # rad/s: the 25 fixed postures' mean peak pitch rates span at least this
MIN_GAIN = 0.2  # the best fixed posture's mean peak is at least 20% below flat flippers'


def threshold_tally(omega_0: float) -> str:
    return f"shock_excess_{omega_0:g}"


def tallies() -> dict:
    """Per-step quantities summed over each episode: ``pitch-rate``'s and each candidate ``shock``'s
    penalty before K."""
    out = {"pitch_rate_incline": lambda m: m.pitch_rate if m.on_incline else 0.0}
    out.update({threshold_tally(t): (lambda m, t=t: shock_excess(m.peak_pitch, t)) for t in THRESHOLDS})
    return out


def probes(robot: RobotSpec, grid: int, tuning: bool = True) -> list[Episode]:
    """Descent's probes, in a fixed order (see the module docstring); ``tuning=False`` leaves out
    those on the tuning staircases."""
    flat = fixed_posture(0.0, 0.0)
    held_out = held_out_stairs(grid, robot)
    out = [Episode("flat", name, 0, stair, 0, flat) for name, stair in table_one(robot).items()]
    out += [Episode("flat", "held-out", i, stair, i, flat) for i, stair in enumerate(held_out)]
    out += _posture_grid(robot, "held-out", [(stair, i) for i, stair in enumerate(held_out)])
    if tuning:
        out += [Episode("flat", "tuning", i, None, s, flat) for i, s in enumerate(RULE_SEEDS)]
        out += _posture_grid(robot, "tuning", [(None, s) for s in RANK_SEEDS])
    return out


def _posture_grid(robot: RobotSpec, name: str, stairs: list) -> list[Episode]:
    """The 25 postures on ``stairs``, each episode numbered posture * len(stairs) + staircase."""
    episodes = posture_episodes(robot, "postures", [(name, stair, seed) for stair, seed in stairs])
    return [Episode(e.probe, e.stair_name, i, e.stair, e.seed, e.policy) for i, e in enumerate(episodes)]


def wide(rows: pd.DataFrame) -> pd.DataFrame:
    return rows.pivot_table(
        index=["backend", "probe", "stair", "episode"], columns="metric", values="value"
    ).reset_index()


def posture_table(rows: pd.DataFrame, robot: RobotSpec) -> pd.DataFrame:
    """Per posture: its mean peak |Omega| and successes on the tuning staircases, Table I and the
    held-out grid (the staircase the unit), and where its Table I peaks fell."""
    w, angles = wide(rows), posture_angles(robot)
    grid = w[w.probe == "postures"]
    out = []
    for k in range(POSTURES * POSTURES):
        row: dict[str, object] = {
            "front": round(float(angles[k // POSTURES]), 3),
            "rear": round(float(angles[k % POSTURES]), 3),
        }
        for group, size in (("tuning", len(RANK_SEEDS)), ("table1", 3), ("held-out", None)):
            if group == "table1":
                own = grid[grid.stair.isin(list(TABLE_I)) & (grid.episode == k)]
            else:
                g = grid[grid.stair == group]
                n = size or len(g) // (POSTURES * POSTURES)
                own = g[(g.episode // n) == k] if n else g.iloc[0:0]
            if not len(own):
                continue
            mean, lo, hi = mean_ci(own[PEAK].values)
            row.update(
                {
                    f"{group} peak": mean,
                    f"{group} peak_lo": lo,
                    f"{group} peak_hi": hi,
                    f"{group} successes": int(own.success.sum()),
                    f"{group} episodes": len(own),
                }
            )
            if group == "table1":
                row["table1 peaks at"] = ", ".join(
                    f"{s}: {peak_phase(table_one(robot)[s], x)}" for s, x in zip(own.stair, own.peak_pitch_rate_x)
                )
        out.append(row)
    return pd.DataFrame(out)


def best_posture(postures: pd.DataFrame) -> pd.Series:
    """The declared best fixed posture: the lowest mean peak on the tuning staircases among the
    postures that descend every one of them (among all, if none does)."""
    every = postures[postures["tuning successes"] == postures["tuning episodes"]]
    pool = every if len(every) else postures
    return pool.loc[pool["tuning peak"].idxmin()]


def peak_phase(stair, x: float) -> str:
    """Where G was when an episode's pitch-rate peak fell: crossing the top nosing (within half a
    tread of it, the landing included), the last one (the same, the ground included), or between."""
    half = stair.tread / 2
    if x < half:
        return "top nosing"
    if x > stair.last_nosing_x - half:
        return "last nosing"
    return "between"


def one_significant_figure(x: float) -> float:
    return float(f"{x:.1g}")


def quarter_rule(flat_tally: np.ndarray, flat_return: np.ndarray) -> float:
    """K such that flat flippers' mean summed penalty is QUARTER of their mean progress return."""
    total = float(np.mean(flat_tally))
    return math.inf if total == 0 else QUARTER * float(np.mean(flat_return)) / total


def reward_rules(rows: pd.DataFrame) -> pd.DataFrame:
    """Each reward's constant by the quarter rule on this engine's flat flippers (tuning staircases
    0-99), and the Spearman rho over the 25 postures (tuning staircases 0-29) between their mean
    return under it and their mean peak: at the rule's constant, and at the registered one."""
    w = wide(rows)
    flat = w[(w.probe == "flat") & (w.stair == "tuning")]
    grid = w[(w.probe == "postures") & (w.stair == "tuning")].copy()
    grid["posture"] = grid.episode // len(RANK_SEEDS)
    candidates = [("pitch-rate", "pitch_rate_incline", math.nan, K_OMEGA)]
    candidates += [("shock", threshold_tally(t), t, K_SHOCK if t == OMEGA_0 else math.nan) for t in THRESHOLDS]
    out = []
    for reward, tally, omega_0, registered in candidates:
        k_rule = one_significant_figure(quarter_rule(flat[tally].values, flat["return"].values))
        rho = ranking(grid, tally, registered) if math.isfinite(registered) else math.nan
        line = {
            "reward": reward,
            "omega_0": omega_0,
            "flat mean penalty sum": float(flat[tally].mean()),
            "flat mean progress": float(flat["return"].mean()),
            "K by the rule": k_rule,
            "rho at the rule's K": ranking(grid, tally, k_rule),
            "registered K": registered,
            "rho at the registered K": rho,
            "ranks as peaks": (rho <= MAX_RHO) if math.isfinite(registered) else "",
        }
        out.append(line)
    table = pd.DataFrame(out)
    shocks = table[table.reward == "shock"]
    chosen = shocks.loc[shocks["rho at the rule's K"].idxmin()]
    table["chosen by the rule"] = (table.reward == "shock") & (table.omega_0 == chosen.omega_0)
    return table


def ranking(grid: pd.DataFrame, tally: str, k: float) -> float:
    """Spearman rho over postures between the mean return under ``return - k * tally - tipped_over``
    and the mean episode peak |Omega|."""
    returns = grid["return"] - k * grid[tally] - grid.tipped_over
    per_posture = pd.DataFrame({"ret": returns, "peak": grid[PEAK], "posture": grid.posture}).groupby("posture").mean()
    return float(spearmanr(per_posture.ret, per_posture.peak).statistic)


def reference(w: pd.DataFrame, probe: str, group: str) -> tuple[float, float, float, int]:
    """Mean peak [95% interval] of ``probe`` over Table I (``group`` "table1") or the held-out grid."""
    own = w[w.probe == probe]
    own = own[own.stair.isin(list(TABLE_I))] if group == "table1" else own[own.stair == "held-out"]
    return (*mean_ci(own[PEAK].values), len(own))


def difficulty(rows: pd.DataFrame, postures: pd.DataFrame) -> pd.DataFrame:
    """v0's worth-learning check on Table I, and flat flippers, the scripted rule and the best fixed
    posture (chosen on the tuning staircases) on Table I and on the held-out grid."""
    w = wide(rows)
    backend = str(w.backend.iloc[0])
    flat_peak = reference(w, "flat", "table1")[0]
    spread = float(postures["table1 peak"].max() - postures["table1 peak"].min())
    gain = 1 - float(postures["table1 peak"].min()) / flat_peak
    line = {"backend": backend, "spread over postures": spread, "lowest below flat": gain}
    for group in ("table1", "held-out"):
        for probe in ("flat", "scripted"):
            m, lo, hi, n = reference(w, probe, group)
            line[f"{probe} {group}"] = f"{m:.2f} [{lo:.2f}, {hi:.2f}] (n={n})"
    if "tuning peak" in postures:
        best = best_posture(postures)
        line["best posture"] = f"({best.front:+.2f}, {best.rear:+.2f}) rad"
        line["best on tuning"] = (
            f"{best['tuning peak']:.2f} [{best['tuning peak_lo']:.2f}, {best['tuning peak_hi']:.2f}]"
        )
        for group in ("table1", "held-out"):
            line[f"best {group}"] = (
                f"{best[f'{group} peak']:.2f} [{best[f'{group} peak_lo']:.2f}, "
                f"{best[f'{group} peak_hi']:.2f}] (n={int(best[f'{group} episodes'])})"
            )
    line.update(
        {
            "tip-overs": int(w.tipped_over.sum()),
            "stalls": int(((w.success == 0) & (w.tipped_over == 0)).sum()),
            "episodes": len(w),
            "worth learning": ("yes" if spread >= MIN_SPREAD and gain >= MIN_GAIN else "no")
            + f" (spread >= {MIN_SPREAD:g} rad/s: {spread >= MIN_SPREAD}; "
            f"lowest >= {MIN_GAIN:.0%} below flat: {gain >= MIN_GAIN})",
        }
    )
    return pd.DataFrame([line])


def checks(rows: pd.DataFrame, robot: RobotSpec) -> dict[str, pd.DataFrame]:
    """The tables ``stairbench calibrate --task descent`` writes beside its rows, by file suffix."""
    postures = posture_table(rows, robot)
    out = {"postures": postures, "difficulty": difficulty(rows, postures)}
    if (rows.stair == "tuning").any():
        out["rewards"] = reward_rules(rows)
    return out
