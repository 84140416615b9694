"""How hard the task is for a backend and robot model, measured without training anything.

``stairbench calibrate --backend B [--task descent]`` runs four probes (five in descent) and reports
the figures that the paper's task-difficulty anchors are checked against (REPRODUCE.md,
"Calibration"; descent's declared check is :func:`descent_difficulty`):

==================  ==================================================================================
probe               what it runs
==================  ==================================================================================
untrained           the learner's initial behaviour (its ``explore``; PPO's: actions ~ N(0, 1) in the
                    normalised action space, clipped to [-1, 1]; SAC's and TD3's: uniform), on ``episodes``
                    generator staircases (``stair`` "generator"); episode ``i`` is staircase seed
                    ``seed + i``, by default 1000-1499, and again on the staircase seeds 0-99 on
                    which the robot model was swept (``stair`` "tuning")
mid-posture         action 0 (both flippers at the middle of [psi_min, psi_max]) on the generator staircases
scripted            the task's scripted rule on the Table I staircases and on the held-out grid
flat                descent only: both flippers held flat, on Table I
postures            every posture of a 5 x 5 grid over [psi_min, psi_max]^2, held fixed, on Table I
==================  ==================================================================================

Rows are tidy (``backend, probe, stair, episode, metric, value``), one per episode and metric, so a
sweep of model parameters is a concatenation of calibrations.  The anchors are judged on the
generator staircases, which are disjoint from the tuning seeds; ``summarise`` gives every success
rate a 95% Wilson interval and every mean return a 95% bootstrap interval, the episode (one
staircase, one seeded policy) being the unit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
from tqdm import tqdm

from stairbench.benchmark.controller import scripted_controller
from stairbench.benchmark.env import StairClimbEnv
from stairbench.benchmark.learners import DEFAULT_LEARNER, get_learner
from stairbench.benchmark.stats import mean_ci
from stairbench.benchmark.spec import DEFAULT_ROBOT, TABLE_I, RobotSpec, StairSpec, held_out_stairs

COLUMNS = ["backend", "probe", "stair", "episode", "metric", "value"]
METRICS = ("return", "success", "length", "progress")
DESCENT_METRICS = ("peak_pitch_rate", "peak_pitch_rate_x", "peak_vertical_accel", "tipped_over")
POSTURES = 5
EPISODES = 500  # a 15% rate is then known to about +-3 points (Wilson, 95%)
SEED = 1000  # the first held-out staircase seed
TUNING_SEEDS = range(100)  # the staircase seeds the robot model's settings were swept on


@dataclass(frozen=True)
class Episode:
    """One calibration episode: which probe, on which staircase, with which policy."""

    probe: str
    stair_name: str
    index: int
    stair: StairSpec | None  # None: the generator, seeded with ``seed``
    seed: int
    policy: object  # (obs, env, rng) -> normalised action


def untrained_policy(explore):
    """A probe policy from a learner's ``explore(rng) -> action``."""
    def policy(obs, env, rng) -> np.ndarray:
        return explore(rng)

    return policy


def mid_posture(obs, env, rng) -> np.ndarray:
    return np.zeros(2)


def fixed_posture(front: float, rear: float):
    def policy(obs, env, rng) -> np.ndarray:
        return env.angles_to_action(np.array([front, rear]))

    return policy


def scripted(obs, env, rng) -> np.ndarray:
    return scripted_controller(env.task)(obs, env)


def plan(episodes: int, seed: int, robot: RobotSpec, grid: int, tuning: bool = True, explore=None,
         task: str = "ascent") -> list[Episode]:
    """Every episode the four probes run, in a fixed order; ``explore`` is the learner's (default PPO's).
    Descent adds a fifth, ``flat``: both flippers held at 0 on Table I, what the posture grid lacks."""
    untrained = untrained_policy(explore or get_learner(DEFAULT_LEARNER).explore)
    overlap = set(TUNING_SEEDS) & set(range(seed, seed + episodes))
    if tuning and overlap:
        raise ValueError(f"the generator staircases (seeds {seed}-{seed + episodes - 1}) must not overlap the tuning "
                         f"seeds {TUNING_SEEDS.start}-{TUNING_SEEDS.stop - 1}; start at seed {TUNING_SEEDS.stop} or later")
    out = [Episode("untrained", "generator", i, None, seed + i, untrained) for i in range(episodes)]
    if tuning:
        out += [Episode("untrained", "tuning", i, None, s, untrained) for i, s in enumerate(TUNING_SEEDS)]
    out += [Episode("mid-posture", "generator", i, None, seed + i, mid_posture) for i in range(episodes)]
    out += [Episode("scripted", name, 0, stair, 0, scripted) for name, stair in TABLE_I.items()]
    out += [Episode("scripted", "held-out", i, stair, i, scripted) for i, stair in enumerate(held_out_stairs(grid, robot))]
    if task == "descent":
        out += [Episode("flat", name, 0, stair, 0, fixed_posture(0.0, 0.0)) for name, stair in TABLE_I.items()]
    angles = np.linspace(robot.psi_min, robot.psi_max, POSTURES)
    k = 0
    for front in angles:
        for rear in angles:
            for name, stair in TABLE_I.items():
                out.append(Episode("postures", name, k, stair, 0, fixed_posture(float(front), float(rear))))
            k += 1
    return out


def run(env: StairClimbEnv, ep: Episode) -> dict:
    obs, _ = env.reset(seed=ep.seed, options={"stair": ep.stair})
    rng = np.random.default_rng(ep.seed)
    while True:
        obs, _, terminated, truncated, info = env.step(ep.policy(obs, env, rng))
        if terminated or truncated:
            return info["episode_stats"]


def calibrate(backend: str, episodes: int = EPISODES, seed: int = SEED, robot: RobotSpec = DEFAULT_ROBOT,
              grid: int = 4, progress: bool = True, tuning: bool = True, explore=None,
              task: str = "ascent") -> pd.DataFrame:
    """Tidy rows of every probe for one backend (see the module docstring); ``tuning=False`` leaves
    out the untrained policy on the tuning seeds; ``explore`` is the untrained learner's (default PPO's)."""
    if not (isinstance(episodes, int) and episodes >= 1):
        raise ValueError(f"calibrate needs episodes >= 1, got {episodes!r}")
    episodes_plan = plan(episodes, seed, robot, grid, tuning, explore, task)
    env = StairClimbEnv(backend=backend, robot=robot, task=task)
    metrics = METRICS + DESCENT_METRICS if task == "descent" else METRICS
    rows = []
    try:
        for ep in tqdm(episodes_plan, desc=f"calibrate {task} {backend}", unit="episode",
                       disable=not progress):
            stats = run(env, ep)
            rows += [(backend, ep.probe, ep.stair_name, ep.index, m, float(stats[m])) for m in metrics]
    finally:
        env.close()
    return pd.DataFrame(rows, columns=COLUMNS)


def wilson(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """The 95% Wilson score interval of a rate of ``successes`` in ``n``."""
    if n == 0:
        return math.nan, math.nan
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def summarise(rows: pd.DataFrame) -> pd.DataFrame:
    """One line per backend, probe and staircase group: mean return with its 95% bootstrap interval,
    success rate with its 95% Wilson interval, number of successes, mean length, and the episodes
    that 10,000 steps would hold at that length (reported beside the paper's ~250; not for the
    posture grid, whose successes count postures)."""
    wide = rows.pivot_table(index=["backend", "probe", "stair", "episode"], columns="metric", values="value")
    out = []
    for (backend, probe, stair), g in wide.groupby(level=["backend", "probe", "stair"], sort=False):
        successes = int(g.success.sum())
        mean, lo, hi = mean_ci(g["return"].values)
        line = {"backend": backend, "probe": probe, "stair": stair, "episodes": len(g),
                "return": mean, "return_lo": lo, "return_hi": hi, "success": successes / len(g),
                "success_lo": wilson(successes, len(g))[0], "success_hi": wilson(successes, len(g))[1],
                "successes": successes, "length": g.length.mean()}
        line["per 10k steps"] = 10_000 / line["length"] if probe != "postures" else math.nan
        if "peak_pitch_rate" in g:
            peak, peak_lo, peak_hi = mean_ci(g.peak_pitch_rate.values)
            line.update({"peak pitch rate": peak, "peak_lo": peak_lo, "peak_hi": peak_hi,
                         "tip-overs": int(g.tipped_over.sum()),
                         "stalls": int(((g.success == 0) & (g.tipped_over == 0)).sum())})
        out.append(line)
    order = {"untrained": 0, "mid-posture": 1, "scripted": 2, "flat": 3, "postures": 4}
    table = pd.DataFrame(out)
    return table.sort_values(["backend", "probe"], key=lambda c: c.map(order) if c.name == "probe" else c,
                             kind="stable").reset_index(drop=True)


# Declared in REPRODUCE.md ("Descent") before any descent training: descent is worth learning in an
# engine when the flipper posture decides its shocks, i.e. both hold on Table I.
MIN_SPREAD = 1.0  # rad/s: the 25 fixed postures' mean peak pitch rates span at least this
MIN_GAIN = 0.2  # the best fixed posture's mean peak is at least 20% below flat flippers'


def peak_phase(stair: StairSpec, x: float) -> str:
    """Where G was when an episode's pitch-rate peak fell: crossing the top nosing (within half a
    tread of it, the landing included), the last one (the same, the ground included), or between."""
    half = stair.tread / 2
    if x < half:
        return "top nosing"
    if x > stair.last_nosing_x - half:
        return "last nosing"
    return "between"


def descent_difficulty(rows: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Per engine: each fixed posture's peak pitch rate on Table I (mean over the three staircases,
    the staircase being the unit, with where each peak fell), and the declared check against
    ``MIN_SPREAD`` and ``MIN_GAIN``: the spread over postures, flat flippers, the best posture and
    the scripted rule, with tip-overs and stalls."""
    wide = rows.pivot_table(index=["backend", "probe", "stair", "episode"], columns="metric", values="value").reset_index()
    angles = np.linspace(DEFAULT_ROBOT.psi_min, DEFAULT_ROBOT.psi_max, POSTURES)
    postures, checks = [], []
    for backend, g in wide.groupby("backend"):
        grid_rows, own = g[g.probe == "postures"], []
        for k, p in grid_rows.groupby("episode"):
            front, rear = angles[int(k) // POSTURES], angles[int(k) % POSTURES]
            phases = [peak_phase(TABLE_I[s], x) for s, x in zip(p.stair, p.peak_pitch_rate_x)]
            mean, lo, hi = mean_ci(p.peak_pitch_rate.values)
            own.append({"backend": backend, "front": round(front, 3), "rear": round(rear, 3),
                        "peak pitch rate": mean, "peak_lo": lo, "peak_hi": hi,
                        **{f"peak {s}": v for s, v in zip(p.stair, p.peak_pitch_rate)},
                        "peaks at": ", ".join(f"{s}: {ph}" for s, ph in zip(p.stair, phases)),
                        "successes": int(p.success.sum()), "tip-overs": int(p.tipped_over.sum())})
        postures += own
        table = pd.DataFrame(own)
        best = table.loc[table["peak pitch rate"].idxmin()]
        scripted = g[(g.probe == "scripted") & g.stair.isin(list(TABLE_I))]
        flat = g[g.probe == "flat"]
        flat_peak, flat_lo, flat_hi = mean_ci(flat.peak_pitch_rate.values)
        spread = float(table["peak pitch rate"].max() - table["peak pitch rate"].min())
        gain = 1 - float(best["peak pitch rate"]) / flat_peak
        s_mean, s_lo, s_hi = mean_ci(scripted.peak_pitch_rate.values)
        checks.append({
            "backend": backend, "spread over postures": spread,
            "flat flippers": f"{flat_peak:.2f} [{flat_lo:.2f}, {flat_hi:.2f}]",
            "best fixed posture": f"{best['peak pitch rate']:.2f} [{best.peak_lo:.2f}, {best.peak_hi:.2f}] "
                                  f"({best.front:+.2f}, {best.rear:+.2f} rad)",
            "best below flat": gain,
            "scripted rule": f"{s_mean:.2f} [{s_lo:.2f}, {s_hi:.2f}]",
            "tip-overs": int(g.tipped_over.sum()),
            "stalls": int(((g.success == 0) & (g.tipped_over == 0)).sum()), "episodes": len(g),
            "worth learning": ("yes" if spread >= MIN_SPREAD and gain >= MIN_GAIN else "no")
                              + f" (spread >= {MIN_SPREAD:g} rad/s: {spread >= MIN_SPREAD}; "
                              f"best >= {MIN_GAIN:.0%} below flat: {gain >= MIN_GAIN})"})
    return pd.DataFrame(postures), pd.DataFrame(checks)
