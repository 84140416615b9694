"""The ``stairbench`` command line: play, list, run, analyze, compare, render."""

from __future__ import annotations

import argparse
import sys

from rich.console import Console
from rich.table import Table

console = Console()


def cmd_play(args) -> int:
    import backends
    from benchmark.controller import ScriptedController
    from benchmark.env import StairClimbEnv
    from benchmark.spec import TABLE_I

    if args.stair not in TABLE_I:
        raise SystemExit(f"unknown stair {args.stair!r}; valid: {sorted(TABLE_I)}")
    if args.backend not in backends.BACKENDS:
        raise SystemExit(f"unknown backend {args.backend!r}; valid: {sorted(backends.BACKENDS)}")
    env = StairClimbEnv(backend=args.backend, reward=args.reward, noise=args.noise, stair=TABLE_I[args.stair])
    controller = ScriptedController()
    obs, info = env.reset(seed=args.seed)
    table = Table(title=f"scripted controller, {args.backend}, {args.stair} staircase")
    for col in ("step", "p_x", "p_y", "psi_front", "psi_rear", "progress", "I [m]", "P/P_max", "reward"):
        table.add_column(col, justify="right")
    done = False
    while not done:
        action = controller(obs, env)
        psi = env.action_to_angles(action)
        obs, reward, terminated, truncated, info = env.step(action)
        done = terminated or truncated
        table.add_row(str(env._t), f"{obs[0]:.3f}", f"{obs[1]:.3f}", f"{psi[0]:.2f}", f"{psi[1]:.2f}",
                      f"{info['progress']:.3f}", f"{info['instability']:.3f}", f"{info['projection']:.3f}",
                      f"{reward:.4f}")
    console.print(table)
    stats = info["episode_stats"]
    outcome = "success" if stats["success"] else next(
        (k for k in ("tipped_over", "physics_blowup", "stuck") if info[k]), "truncated")
    console.print(f"outcome: [bold]{outcome}[/bold]  return {stats['return']:.3f}  steps {stats['length']}  "
                  f"mean I {stats['instability']:.4f} m  mean P/P_max {stats['projection']:.3f}")
    env.close()
    return 0 if stats["success"] else 1


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="stairbench", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    play = sub.add_parser("play", help="run the scripted controller on one Table I staircase")
    play.add_argument("--backend", default="mujoco")
    play.add_argument("--stair", default="big")
    play.add_argument("--reward", default="default")
    play.add_argument("--noise", default="none")
    play.add_argument("--seed", type=int, default=0)
    play.set_defaults(func=cmd_play)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
