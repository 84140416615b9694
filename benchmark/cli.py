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


def cmd_list(args) -> int:
    from benchmark.conditions import grid

    specs = grid(args.backend, args.conditions, args.seeds, args.steps)
    table = Table(title=f"{len(specs)} runs")
    for col in ("backend", "reward", "noise", "seeds", "steps"):
        table.add_column(col)
    seen = {}
    for s in specs:
        seen.setdefault((s.backend, s.condition), []).append(s.seed)
    for (backend, cond), seeds in seen.items():
        table.add_row(backend, cond.reward, cond.noise, ",".join(map(str, seeds)), str(args.steps))
    console.print(table)
    return 0


def cmd_run(args) -> int:
    from pathlib import Path

    from benchmark.conditions import grid
    from benchmark.runner import LocalExecutor, RayExecutor, is_complete, load_config, sweep

    config = load_config(args.config)
    specs = grid(args.backend, args.conditions, args.seeds, args.steps)
    out = Path(args.out)
    todo = [s for s in specs if not is_complete(out, s, config)]
    console.print(f"{len(specs)} runs in the grid, {len(specs) - len(todo)} already completed, {len(todo)} to run "
                  f"with the {args.executor} executor")
    if args.dry_run:
        for s in todo:
            console.print(f"  would run {s.relpath} ({s.steps} steps)")
        return 0
    if args.executor == "ray":
        executor = RayExecutor(address=args.address, num_cpus=args.workers)
    else:
        executor = LocalExecutor(args.workers)
    try:
        summary = sweep(specs, out, config, executor)
    finally:
        if hasattr(executor, "close"):
            executor.close()
    console.print(f"completed {len(summary['completed'])}, skipped {len(summary['skipped'])}, "
                  f"failed {len(summary['failed'])}")
    for run in summary["failed"]:
        console.print(f"  [red]failed[/red] {run}: see {out / run / 'manifest.json'}")
    console.print(f"results are in {out.resolve()}")
    return 1 if summary["failed"] else 0


def add_grid_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--backend", nargs="+", default=None, help="backends (default: every registered one)")
    p.add_argument("--conditions", nargs="+", default=["paper"],
                   help="'paper' for the paper's six, or reward[-noise] names")
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--steps", type=int, default=10_000, help="PPO time steps per run (paper: 10,000)")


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

    lst = sub.add_parser("list", help="print the experiment grid")
    add_grid_arguments(lst)
    lst.set_defaults(func=cmd_list)

    run = sub.add_parser("run", help="train every run of the grid that is not already completed")
    add_grid_arguments(run)
    run.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    run.add_argument("--executor", choices=["local", "ray"], default="local")
    run.add_argument("--address", default=None, help="Ray cluster address (default: start a local one)")
    run.add_argument("--out", default="results/runs")
    run.add_argument("--config", default=None, help="a PPO config YAML instead of the package's ppo.yaml")
    run.add_argument("--dry-run", action="store_true")
    run.set_defaults(func=cmd_run)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ValueError as err:
        console.print(f"[red]error:[/red] {err}")
        return 2


if __name__ == "__main__":
    sys.exit(main())
