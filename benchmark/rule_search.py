"""A scripted ascent rule for a robot on which the default robot's rule fails.

``python -m stairbench.benchmark.rule_search --robot NAME [--backend mujoco]`` drives every rule
of :data:`GRID` (the form of :class:`~stairbench.benchmark.controller.AscentController`) on the
first tuning staircases, generator seeds :data:`TUNING`, and prints the rule it keeps: the most
staircases climbed, then the shortest mean episode over those climbed, then the fewest values
away from the default rule's.  Table I and the held-out grid are never driven here, so that the
rule is reported on staircases it was not chosen on.  The tidy rows (``rule, seed, success,
length``) go to ``--out``.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from stairbench.benchmark import calibrate
from stairbench.benchmark.calibrate import Episode
from stairbench.benchmark.controller import AscentController
from stairbench.benchmark.env import TraversalEnv
from stairbench.core.robots import get_robot

GRID = {
    "mount_height": (0.1, 0.2, 0.3),
    "mount_reach": (0.5, 0.7, 0.9),
    "front_mount": (0.5, 0.8, 1.1),
    "front_rest": (0.0, 0.2),
    "rear_push": (-0.3, -0.6),
    "rear_rest": (0.3, 0.0, -0.3),
}
TUNING = range(30)


def rules() -> list[AscentController]:
    return [AscentController(**dict(zip(GRID, values))) for values in itertools.product(*GRID.values())]


def away_from_default(values: dict) -> int:
    """How many of a rule's values differ from the default rule's."""
    default = dataclasses.asdict(AscentController())
    return sum(values[name] != default[name] for name in default)


def drive(env: TraversalEnv, rule: AscentController, seed: int) -> tuple[bool, int]:
    """Whether ``rule`` climbs generator staircase ``seed``, and in how many steps (one calibration
    episode, as ``stairbench calibrate`` runs its tuning probes)."""
    episode = Episode("rule", "tuning", seed, None, seed, lambda obs, env, rng: rule(obs, env))
    stats = calibrate.run(env, episode, {})
    return bool(stats["success"]), int(stats["length"])


def search(robot: str, backend: str = "mujoco", progress: bool = True) -> pd.DataFrame:
    """One row per rule and tuning staircase."""
    env = TraversalEnv(backend=backend, robot=robot)
    rows = []
    try:
        for k, rule in enumerate(tqdm(rules(), desc=f"rules for {robot}, {backend}", disable=not progress)):
            for seed in TUNING:
                climbed, length = drive(env, rule, seed)
                rows.append({"rule": k, **dataclasses.asdict(rule), "seed": seed, "success": climbed, "length": length})
    finally:
        env.close()
    return pd.DataFrame(rows)


def ranked(rows: pd.DataFrame) -> pd.DataFrame:
    """The rules, best first, by the declared order."""
    by_rule = rows.groupby("rule")
    table = pd.DataFrame(
        {
            "climbed": by_rule.success.sum(),
            "length": rows[rows.success].groupby("rule").length.mean(),
        }
    ).fillna({"length": np.inf})
    fields = list(dataclasses.asdict(AscentController()))
    table = table.join(by_rule[fields].first())
    table["away"] = [away_from_default(values) for values in table[fields].to_dict("records")]
    return table.sort_values(["climbed", "length", "away"], ascending=[False, True, True], kind="stable")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m stairbench.benchmark.rule_search", description=__doc__)
    parser.add_argument("--robot", required=True, help="a registered robot")
    parser.add_argument("--backend", default="mujoco")
    parser.add_argument("--out", type=Path, help="write the tidy rows here (CSV)")
    args = parser.parse_args(argv)
    get_robot(args.robot)  # an unknown name is refused before any episode
    rows = search(args.robot, args.backend)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        rows.to_csv(args.out, index=False)
    best = ranked(rows)
    print(best.head(10).to_string())
    print(f"kept: {AscentController(**best.iloc[0][list(GRID)].to_dict())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
