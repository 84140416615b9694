"""The ``stairbench`` command line: play, list, calibrate, tune, run, evaluate, analyze, compare, render."""

# The face of the package: it stands above every part and may import any of them; no part imports it.

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pandas as pd
from rich import box
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from stairbench import backends
from stairbench.analysis.verdicts import LEGEND, verdict_grid
from stairbench.benchmark.conditions import grid
from stairbench.benchmark.env import TraversalEnv
from stairbench.benchmark.evaluation import fill_in, transfer_to_robot
from stairbench.benchmark.learners import LEARNERS, get_learner
from stairbench.benchmark.noise import NOISE_LEVELS
from stairbench.benchmark.plugins import RECORD, PluginError, load_plugins, not_given, record, resolved
from stairbench.benchmark.runner import CLAIMS, LocalExecutor, RayExecutor, is_complete, load_config, sweep
from stairbench.benchmark.store import load_policy, load_run, verify_run
from stairbench.benchmark.tasks import DEFAULT_TASK, calibration_stem
from stairbench.core.provenance import origin
from stairbench.core.robots import DEFAULT_ROBOT_NAME, ROBOTS, get_robot
from stairbench.core.spec import TABLE_I, check_held_out_grid, table_one
from stairbench.rewards import REWARDS

# Imported by the verbs that need them, being slow to import (seconds on this machine) and needed
# by no other verb: torch and SB3 (benchmark.training, benchmark.calibrate), matplotlib and seaborn
# (analysis.pipeline), scipy's statistics (analysis.compare), imageio (render).

console = Console()


def print_table(df, title: str, markdown: bool = False) -> None:
    """A rich table on a terminal; whole cells in Markdown elsewhere (a log or a pipe has no width
    to squeeze them into), or when asked for."""
    if markdown or not console.is_terminal:
        print(f"{title}\n\n{df.to_markdown(index=False, floatfmt='.3f')}")
        return
    table = Table(title=title)
    for col in df.columns:
        table.add_column(str(col), justify="right", overflow="fold")
    for row in df.itertuples(index=False):
        table.add_row(*(f"{v:.3f}" if isinstance(v, float) else str(v) for v in row))
    console.print(table)


def cmd_play(args) -> int:
    if args.stair not in TABLE_I:
        raise SystemExit(f"unknown stair {args.stair!r}; valid: {sorted(TABLE_I)}")
    if args.backend not in backends.BACKENDS:
        raise SystemExit(f"unknown backend {args.backend!r}; valid: {sorted(backends.BACKENDS)}")
    if args.film:
        check_film(args.film, "--film")
    robot = get_robot(args.robot)
    env = TraversalEnv(
        backend=args.backend,
        reward=args.reward,
        noise=args.noise,
        stair=table_one(robot)[args.stair],
        task=args.task,
        robot=robot,
        render_mode="rgb_array" if args.film else None,
    )
    controller = env.task.scripted(env.robot)
    obs, info = env.reset(seed=args.seed)
    frames = [env.render()] if args.film else []
    table = Table(title=f"scripted controller, {args.task}, robot {args.robot}, {args.backend}, {args.stair} staircase")
    motion = ["peak pitch rate"] if env.reads_motion else []
    for col in ("step", "p_x", "p_y", "psi_front", "psi_rear", "progress", "I [m]", "P/P_max", *motion, "reward"):
        table.add_column(col, justify="right")
    done = False
    while not done:
        action = controller(obs, env)
        psi = env.action_to_angles(action)
        obs, reward, terminated, truncated, info = env.step(action)
        done = terminated or truncated
        if args.film:
            frames.append(env.render())
        table.add_row(
            str(env._t),
            f"{obs[0]:.3f}",
            f"{obs[1]:.3f}",
            f"{psi[0]:.2f}",
            f"{psi[1]:.2f}",
            f"{info['progress']:.3f}",
            f"{info['instability']:.3f}",
            f"{info['projection']:.3f}",
            *([f"{info['pitch_rate_peak']:.2f}"] if env.reads_motion else []),
            f"{reward:.4f}",
        )
    console.print(table)
    stats = info["episode_stats"]
    outcome = (
        "success"
        if stats["success"]
        else next((k for k in ("tipped_over", "physics_blowup", "stuck") if info[k]), "truncated")
    )
    peak = f"  peak pitch rate {stats['peak_pitch_rate']:.2f} rad/s" if env.reads_motion else ""
    console.print(
        f"outcome: [bold]{outcome}[/bold]  return {stats['return']:.3f}  steps {stats['length']}  "
        f"mean I {stats['instability']:.4f} m  mean P/P_max {stats['projection']:.3f}{peak}"
    )
    if args.film:
        write_film(Path(args.film), frames, env.backend.control_period)
    env.close()
    return 0 if stats["success"] else 1


FILMS = (".gif", ".png")


def check_film(path: str, option: str) -> None:
    """Refuse, before any episode runs, a film that :func:`write_film` cannot write."""
    if Path(path).suffix.lower() not in FILMS:
        raise SystemExit(f"{option} writes {' or '.join(FILMS)}, not {path!r}")


def write_film(path: Path, frames: list, period: float) -> None:
    """An episode's frames as a GIF (one frame per control period), or as a PNG of its middle frame
    (on a climb, the robot on the stairs)."""
    import imageio.v2 as imageio

    still = path.suffix.lower() == ".png"
    if still:
        imageio.imwrite(path, frames[len(frames) // 2])
    else:
        imageio.mimsave(path, frames, duration=period, loop=0)
    console.print(f"{len(frames)} frames: {'the middle one' if still else 'all'} in {path.resolve()}", soft_wrap=True)


def cmd_list(args) -> int:
    rows = [("reward", name, origin(fn.__module__)) for name, fn in sorted(REWARDS.items())]
    rows += [
        ("noise", f"{name} (xi {NOISE_LEVELS[name]:g})", origin(NOISE_LEVELS.module(name)))
        for name in sorted(NOISE_LEVELS)
    ]
    rows += [("backend", name, origin(cls.__module__)) for name, cls in sorted(backends.BACKENDS.items())]
    rows += [
        ("learner", f"{name} (configurations {', '.join(lrn.configs)})", origin(lrn.module))
        for name, lrn in sorted(LEARNERS.items())
    ]
    rows += [
        ("robot", f"{name} ({robot.total_mass:g} kg, H_critical {robot.h_critical:.3f} m)", origin(ROBOTS.module(name)))
        for name, robot in sorted(ROBOTS.items())
    ]
    print_table(pd.DataFrame(rows, columns=["kind", "name", "from"]), "registered names")
    learner = args.learner or "ppo"
    specs = grid(args.backend, args.conditions, args.seeds, args.steps, learner, args.task, args.robot)
    table = Table(title=f"{len(specs)} runs of learner {learner}, {args.task}, robot {args.robot}")
    for col in ("backend", "reward", "noise", "seeds", "steps"):
        table.add_column(col)
    seen: dict[tuple, list[int]] = {}
    for s in specs:
        seen.setdefault((s.backend, s.condition), []).append(s.seed)
    for (backend, cond), seeds in seen.items():
        table.add_row(backend, cond.reward, cond.noise, ",".join(map(str, seeds)), str(args.steps))
    console.print(table)
    return 0


def eval_backends(names: list[str] | None, specs) -> list[str]:
    """The engines every final policy is tested in: those named, or else the engines trained."""
    chosen = sorted(names) if names else sorted({s.backend for s in specs})
    unknown = [b for b in chosen if b not in backends.BACKENDS]
    if unknown:
        raise ValueError(f"unknown --eval-backends {unknown}; valid backends: {sorted(backends.BACKENDS)}")
    return chosen


def cmd_run(args) -> int:
    config = load_config(args.config, args.learner).with_plugins(args.plugin).with_evaluation(grid=args.eval_grid)
    check_held_out_grid(config.evaluation.grid)  # before any training, not in every worker
    specs = grid(args.backend, args.conditions, args.seeds, args.steps, config.learner, args.task, args.robot)
    config = config.with_evaluation(backends=eval_backends(args.eval_backends, specs))
    out = Path(args.out)
    todo = [s for s in specs if not is_complete(out, s, config)]
    console.print(
        f"{len(specs)} runs in the grid, {len(specs) - len(todo)} already completed, {len(todo)} to run "
        f"with the {args.executor} executor"
    )
    if args.dry_run:
        for s in todo:
            console.print(f"  would run {s.relpath} ({s.steps} steps)")
        return 0
    executor: LocalExecutor | RayExecutor
    if args.executor == "ray":
        executor = RayExecutor(address=args.address, num_cpus=args.workers)
    else:
        executor = LocalExecutor(args.workers)
    try:
        summary = sweep(specs, out, config, executor)
    finally:
        if hasattr(executor, "close"):
            executor.close()
    console.print(
        f"completed {len(summary['completed'])}, skipped {len(summary['skipped'])}, failed {len(summary['failed'])}"
    )
    for run in summary["claimed elsewhere"]:
        console.print(f"  skipped {run}: another process running on this tree has claimed it ({CLAIMS}/)")
    for run in summary["failed"]:
        console.print(f"  [red]failed[/red] {run}: see {out / run / 'manifest.json'}")
    console.print(f"results are in {out.resolve()}")
    return 1 if summary["failed"] else 0


def cmd_calibrate(args) -> int:
    from stairbench.benchmark.calibrate import calibrate, summarise, task_part

    if args.backend not in backends.BACKENDS:
        raise ValueError(f"unknown backend {args.backend!r}; valid backends: {sorted(backends.BACKENDS)}")
    explore = get_learner(args.learner).explore
    robot = get_robot(args.robot)
    rows = calibrate(
        args.backend,
        args.episodes,
        args.seed,
        robot=robot,
        grid=check_held_out_grid(args.grid),
        tuning=not args.no_tuning,
        explore=explore,
        task=args.task,
    )
    summary = summarise(rows)
    print_table(
        summary.drop(columns="backend"),
        f"{args.task} difficulty, robot {args.robot}, {args.backend} "
        f"({args.episodes} generator staircases from seed {args.seed}"
        + ("" if args.no_tuning else "; tuning: seeds 0-99")
        + f"; untrained: {args.learner}'s)",
    )
    out = Path(
        args.out or f"results/calibration/{calibration_stem(args.backend, args.task, args.robot, args.learner)}.csv"
    )
    summary_path = out.with_name(out.stem + "_summary.csv")
    out.parent.mkdir(parents=True, exist_ok=True)
    rows.to_csv(out, index=False, float_format="%.17g")
    summary.to_csv(summary_path, index=False, float_format="%.6g")
    console.print(f"tidy rows in {out.resolve()}, summary in {summary_path.resolve()}")
    own = task_part(args.task)
    checks = own.checks(rows, robot) if own else {}
    for name, table in checks.items():
        path = out.with_name(f"{out.stem}_{name}.csv")
        table.to_csv(path, index=False, float_format="%.6g")
        print_table(table, f"{args.task} {name}, {args.backend} (declared check)")
        console.print(f"{name} in {path.resolve()}")
    return 0


def cmd_tune(args) -> int:
    from stairbench.benchmark.tune import reference, tune

    out = Path(args.out or f"results/tuning/{args.learner}")
    if args.reference:
        ref = reference(args.learner, args.steps, out, args.backend, args.seeds, args.staircases)
        console.print(
            f"{ref['config_name']}, {args.learner}'s default configuration, scored as a trial: mean R(tau) "
            f"{ref['score']:.3f} on the tuning staircases ({', '.join(f'{s:.3f}' for s in ref['scores'])}), "
            f"{ref['seconds']:.0f} s; in {ref['path'].resolve()}",
            soft_wrap=True,
        )
        return 0
    done = tune(
        args.learner,
        args.trials,
        args.steps,
        out,
        backend=args.backend,
        seeds=args.seeds,
        sampler_seed=args.seed,
        staircases=args.staircases,
        progress=True,
    )
    if done["interrupted"]:
        console.print(f"trials {done['interrupted']}, left running by an interrupted study, marked failed")
    console.print(
        f"best trial {done['best']}, mean R(tau) {done['score']:.3f} on the tuning staircases, "
        f"{done['seconds']:.0f} s; trials in {done['trials'].resolve()}, the study in "
        f"{done['storage'].resolve()}, the configuration in {done['config'].resolve()}",
        soft_wrap=True,
    )
    return 0


def cmd_evaluate(args) -> int:
    if args.robot:
        if args.replace:
            raise ValueError("--replace replaces a run's own robot's rows; it does not combine with --robot")
        summary = transfer_to_robot(Path(args.runs), args.robot, args.backend, args.conditions, args.task)
        written = f"robots.csv files (on robot {args.robot})"
    else:
        if args.conditions or args.task:
            raise ValueError("--conditions and --task choose the runs to evaluate on another --robot")
        summary = fill_in(Path(args.runs), args.backend, replace=args.replace)
        written = "evaluation.csv files"
    for reason in summary["refused"]:
        console.print(f"[red]refused:[/red] {escape(reason)}", soft_wrap=True)
    console.print(
        f"evaluated {len(summary['evaluated'])} runs, {len(summary['up to date'])} already up to date, "
        f"{len(summary['refused'])} refused; {written} are in {Path(args.runs).resolve()}"
    )
    return 1 if summary["refused"] else 0


def cmd_analyze(args) -> int:
    from stairbench.analysis.pipeline import analyze, parse_variant

    variants = dict(parse_variant(v) for v in args.variant)
    written = analyze(
        Path(args.runs),
        Path(args.out),
        args.allow_incomplete,
        variants,
        figures=not args.no_figures,
        calibration=Path(args.calibration),
        tuning=Path(args.tuning),
    )
    where = written.first.resolve()  # the main part's folder, or the first part's in a tree without it
    print_grid(pd.read_csv(where / "claims.csv"))
    figures = "figures not drawn" if args.no_figures else f"figures in {where / 'figures'}"
    console.print(f"tables in {where / 'tables'}, {figures}, report at {written.report.resolve()}", soft_wrap=True)
    return 0


def print_grid(claims: pd.DataFrame) -> None:
    """The verdict grid of ``claims.csv`` as REPORT.md opens with it, compact for a terminal: each
    claim by its key (REPORT.md has its sentence), each column headed engine, configuration, runs."""
    grid = verdict_grid(claims).drop(columns=["claim", "interval at the most runs", "paper: holds when"])
    grid.insert(0, "claim", list(claims.drop_duplicates("claim").claim))
    if not console.is_terminal:  # a log or a pipe has no width to squeeze the columns into
        print(f"the paper's claims\n\n{grid.to_markdown(index=False)}\n\n{LEGEND}")
        return
    table = Table(
        title="the paper's claims (REPORT.md has each one's sentence and interval)",
        caption=LEGEND,
        box=box.SIMPLE_HEAD,
        pad_edge=False,
    )
    for col in grid.columns:
        table.add_column(col.replace(" ", "\n"), justify="left" if col == "claim" else "center", no_wrap=True)
    for row in grid.itertuples(index=False):
        table.add_row(*map(str, row))
    console.print(table)


def cmd_compare(args) -> int:
    from stairbench.analysis.compare import compare

    result = compare(Path(args.new), Path(args.baseline), args.allow_incomplete)
    table = result.table
    verdict = "all metrics within tolerance" if result.ok else f"{(~table.ok).sum()} metrics outside tolerance"
    incomplete = args.require_all and bool(result.missing)
    if incomplete:
        verdict += f"; --require-all: {len(result.missing)} baseline runs have no new counterpart"
    ok = result.ok and not incomplete
    if args.format == "json":
        print(
            json.dumps(
                {
                    "new": args.new,
                    "baseline": args.baseline,
                    "summary": result.summary(),
                    "mode": result.mode,
                    "ok": ok,
                    "verdict": verdict,
                    "compared": result.compared,
                    "missing": result.missing,
                    "unpaired": result.unpaired,
                    "damaged": result.damaged,
                    "rows": table.to_dict(orient="records"),
                },
                indent=2,
            )
        )
        return 0 if ok else 1
    shown = table.assign(diff=table["diff"].map("{:+.4f}".format), ok=table.ok.map({True: "ok", False: "OUT"}))
    print_table(shown, f"{args.new} against {args.baseline}", markdown=args.format == "markdown")
    print(result.summary())
    if args.list_missing or incomplete:
        for run in result.missing:
            print(f"  no new run: {run}")
    print(verdict)
    return 0 if ok else 1


def cmd_render(args) -> int:
    from stairbench.benchmark.learners.protocol import make_env, run_test_episode

    if args.stair not in TABLE_I:
        raise ValueError(f"unknown stair {args.stair!r}; valid: {sorted(TABLE_I)}")
    check_film(args.out, "--out")
    verify_run(Path(args.run_dir))  # a run directory is its path's run, its files its manifest's
    spec, cfg = load_run(args.run_dir)
    model = load_policy(args.run_dir)
    env = make_env(spec, cfg, table_one(get_robot(spec.robot))[args.stair], render_mode="rgb_array")
    frames = []
    stats = run_test_episode(model, env, seed=0, on_state=lambda: frames.append(env.render()))
    env.close()
    console.print(f"return {stats['return']:.3f}, success {stats['success']}")
    write_film(Path(args.out), frames, cfg["env"]["control_period"])
    return 0


def add_grid_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--backend", nargs="+", default=None, help="backends (default: every registered one)")
    p.add_argument(
        "--conditions", nargs="+", default=["paper"], help="'paper' for the paper's six, or reward[-noise] names"
    )
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--steps", type=int, default=10_000, help="environment steps per run (paper: 10,000)")
    p.add_argument(
        "--learner",
        default=None,
        help="a registered learner (ppo, the default, sac, td3, or a plugin's); see 'stairbench list'",
    )
    p.add_argument(
        "--task",
        default=DEFAULT_TASK,
        help="a registered task: ascent (the paper's; default), descent ('paper' then adds its rewards "
        "pitch-rate and shock), or a plugin's",
    )
    add_robot_argument(p)


def add_robot_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--robot",
        default=DEFAULT_ROBOT_NAME,
        help="a registered robot: default (our Absolem-class robot, the baselines'), jaguar (the follow-up's "
        "Jaguar V4), or a plugin's",
    )


DESCRIPTION = """\
Train and evaluate flipper control of a tracked robot on staircases (Mitriakov et al., FUZZ-IEEE
2020) in MuJoCo, PyBullet and DART, and decide the paper's claims from the runs.

The usual order:
  play       watch the scripted rule climb one staircase (no training)
  calibrate  measure a task's difficulty in an engine, without training
  list       show the grid of runs and where each reward, engine and learner comes from
  run        train every run of the grid that is not done yet (resumable), and evaluate it
  analyze    the paper's tables, figures and claims from a tree of runs (reads only)
  compare    your runs beside the stored baselines
and, when needed: evaluate (an engine a run lacks), tune (a seeded hyperparameter study),
render (a GIF of a stored policy)."""

EXAMPLE = """\
example, one condition in MuJoCo, then its analysis against the stored runs:
  stairbench run --backend mujoco --conditions default-none --seeds 3 --out runs
  stairbench analyze runs --out report --allow-incomplete
  stairbench compare runs --baseline results/baselines

'stairbench COMMAND --help' describes each command."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="stairbench", description=DESCRIPTION, epilog=EXAMPLE, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True)
    plugins = argparse.ArgumentParser(add_help=False)
    plugins.add_argument(
        "--plugin",
        action="append",
        default=[],
        metavar="MODULE",
        help="a module name or .py file that registers rewards, noise levels, backends, learners, tasks or robots "
        "(repeatable; installed entry points load by themselves)",
    )

    play = sub.add_parser("play", parents=[plugins], help="run the scripted controller on one Table I staircase")
    play.add_argument("--backend", default="mujoco")
    play.add_argument("--stair", default="big")
    play.add_argument("--reward", default="default")
    play.add_argument("--noise", default="none")
    play.add_argument("--seed", type=int, default=0)
    play.add_argument(
        "--task", default=DEFAULT_TASK, help="a registered task: ascent (default), descent, or a plugin's"
    )
    play.add_argument(
        "--film", default=None, help="also film the episode: a .gif of every step, or a .png of the middle one"
    )
    add_robot_argument(play)
    play.set_defaults(func=cmd_play)

    lst = sub.add_parser("list", parents=[plugins], help="print the experiment grid and where each name comes from")
    add_grid_arguments(lst)
    lst.set_defaults(func=cmd_list)

    run = sub.add_parser("run", parents=[plugins], help="train every run of the grid that is not already completed")
    add_grid_arguments(run)
    run.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    run.add_argument("--executor", choices=["local", "ray"], default="local")
    run.add_argument("--address", default=None, help="Ray cluster address (default: start a local one)")
    run.add_argument("--out", default="results/runs")
    run.add_argument(
        "--config",
        default=None,
        help="a registered configuration by name (default: the learner's own; ppo's are ppo2 and sb3) or a YAML file",
    )
    run.add_argument(
        "--eval-grid", type=int, default=None, help="side of the held-out evaluation grid (default: the config's, 4)"
    )
    run.add_argument(
        "--eval-backends",
        nargs="+",
        default=None,
        help="engines each final policy is evaluated in (default: the engines trained)",
    )
    run.add_argument("--dry-run", action="store_true")
    run.set_defaults(func=cmd_run)

    cal = sub.add_parser(
        "calibrate", parents=[plugins], help="task difficulty without training: untrained, fixed and scripted policies"
    )
    cal.add_argument("--backend", default="mujoco")
    cal.add_argument("--learner", default="ppo", help="whose untrained policy the 'untrained' probe runs")
    cal.add_argument("--task", default=DEFAULT_TASK, help="a registered task: ascent (default), descent, or a plugin's")
    add_robot_argument(cal)
    cal.add_argument("--episodes", type=int, default=500, help="generator staircases for the untrained policy")
    cal.add_argument(
        "--seed", type=int, default=1000, help="the first generator staircase seed (past the tuning seeds 0-99)"
    )
    cal.add_argument("--no-tuning", action="store_true", help="leave out the probes on the tuning staircases")
    cal.add_argument("--grid", type=int, default=4, help="side of the held-out grid (default 4, the runs' own)")
    cal.add_argument(
        "--out",
        default=None,
        help="tidy CSV (default: results/calibration/<backend>[-<task>][-<robot>][-<learner>].csv)",
    )
    cal.set_defaults(func=cmd_calibrate)

    tun = sub.add_parser(
        "tune",
        parents=[plugins],
        help="tune a learner's hyperparameters with Optuna, the same budget for every learner",
    )
    tun.add_argument("--learner", required=True, help="ppo, sac or td3")
    tun.add_argument("--trials", type=int, default=20, help="the declared budget (docs/tuning-declaration.md)")
    tun.add_argument("--steps", type=int, default=10_000, help="environment steps per training run (paper: 10,000)")
    tun.add_argument("--seeds", type=int, default=2, help="training seeds per trial (90000, 90001, ...)")
    tun.add_argument("--backend", default="mujoco")
    tun.add_argument("--seed", type=int, default=0, help="the sampler's seed")
    tun.add_argument(
        "--staircases",
        type=int,
        default=20,
        help="tuning-range generator staircases a trial is scored on (seeds 0 to N-1, N <= 100)",
    )
    tun.add_argument("--out", default=None, help="default: results/tuning/<learner>")
    tun.add_argument(
        "--reference",
        action="store_true",
        help="instead of the study: score the learner's default configuration as a trial (reference.json)",
    )
    tun.set_defaults(func=cmd_tune)

    ev = sub.add_parser(
        "evaluate", parents=[plugins], help="evaluate stored policies in every backend they lack (resumable)"
    )
    ev.add_argument("runs", help="a directory written by 'stairbench run'")
    ev.add_argument("--backend", nargs="+", default=None, help="test backends (default: every registered one)")
    ev.add_argument(
        "--replace",
        action="store_true",
        help="evaluate again in --backend and replace its rows (after its model changed)",
    )
    ev.add_argument(
        "--robot",
        default=None,
        help="cross-robot transfer: evaluate the policies of every other robot on this one, in each run's "
        "own engine unless --backend names others; rows go to each run's robots.csv",
    )
    ev.add_argument(
        "--conditions", nargs="+", default=None, help="with --robot: only these conditions (e.g. default-none)"
    )
    ev.add_argument("--task", nargs="+", default=None, help="with --robot: only these tasks' runs")
    ev.set_defaults(func=cmd_evaluate)

    ana = sub.add_parser("analyze", help="tables, figures, claims and REPORT.md from a results directory")
    ana.add_argument("runs", help="a directory written by 'stairbench run'")
    ana.add_argument("--out", default="results")
    ana.add_argument(
        "--variant",
        action="append",
        default=[],
        metavar="NAME=DIR",
        help="another PPO configuration's result tree, analysed beside RUNS (repeatable)",
    )
    ana.add_argument(
        "--allow-incomplete",
        action="store_true",
        help="report on the runs there are when some are missing, failed or damaged",
    )
    ana.add_argument(
        "--no-figures",
        action="store_true",
        help="every table, claim and REPORT.md, without drawing the figures (nine tenths of the time)",
    )
    ana.add_argument(
        "--calibration",
        default="results/calibration",
        help="the folder of 'stairbench calibrate' files a task's report reads (default: the stored ones)",
    )
    ana.add_argument(
        "--tuning",
        default="results/tuning",
        help="the folder of 'stairbench tune' studies REPORT.md sums up, if it exists (default: the stored ones)",
    )
    ana.set_defaults(func=cmd_analyze)

    cmp_ = sub.add_parser("compare", help="compare final metrics with stored baselines; non-zero exit if outside")
    cmp_.add_argument("new")
    cmp_.add_argument("--baseline", default="results/baselines")
    cmp_.add_argument(
        "--allow-incomplete",
        action="store_true",
        help="compare the verified runs when some are damaged, and list those left out",
    )
    cmp_.add_argument(
        "--list-missing",
        action="store_true",
        help="name every baseline run of the new tree's seeds that the new tree lacks",
    )
    cmp_.add_argument(
        "--require-all",
        action="store_true",
        help="fail when a baseline run of the new tree's seeds has no new counterpart (whole sweeps in CI)",
    )
    cmp_.add_argument(
        "--format",
        choices=["table", "markdown", "json"],
        default="table",
        help="table (whole cells when not a terminal), markdown, or json for scripts",
    )
    cmp_.set_defaults(func=cmd_compare)

    ren = sub.add_parser("render", parents=[plugins], help="GIF of a trained policy on a Table I staircase")
    ren.add_argument("run_dir")
    ren.add_argument("--stair", default="big")
    ren.add_argument("--out", default="climb.gif")
    ren.set_defaults(func=cmd_render)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if hasattr(args, "plugin"):
            args.plugin = resolved(args.plugin)
            if args.command == "run":
                missing = not_given(Path(args.out), args.plugin)
                if missing:
                    raise PluginError(
                        f"{Path(args.out) / RECORD} records plugins this command does not load: "
                        f"{', '.join(missing)}; a recorded plugin is provenance, not an instruction: "
                        "pass each with --plugin, or install it"
                    )
                record(Path(args.out), args.plugin)
            load_plugins(args.plugin)
        return args.func(args)
    except (ValueError, FileNotFoundError) as err:
        # soft wrap: an error is one line in a log, and its paths and names stay whole
        console.print(f"[red]error:[/red] {escape(str(err))}", soft_wrap=True)
        return 2


if __name__ == "__main__":
    sys.exit(main())
