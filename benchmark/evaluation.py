"""A final policy, evaluated once, in every engine: the rows behind generalisation and transfer.

Each trained policy runs deterministically on the three Table I staircases and on the held-out
grid (:func:`stairbench.core.spec.held_out_stairs`) in every registered backend, its own included.  The
runner does it inside the worker right after training, so the cost runs in parallel with the other
runs and ``stairbench analyze`` only reads; ``stairbench evaluate RUNS`` fills in what is missing
(runs made before this stage, or a backend registered after them) without retraining anything, and
``--replace`` evaluates again in a backend whose model changed.

Rows are tidy, one per episode and metric, and carry the engine the policy was trained in
(``backend``) and the one it is tested in (``test_backend``).

Cross-robot transfer (``stairbench evaluate RUNS --robot NAME``) runs each policy on another
robot, on that robot's own Table I and held-out grid, in the run's own engine unless ``--backend``
names others; its rows, with the ``test_robot``, go to the run's ``robots.csv``.  The observation's
and the action's scaling are the policy's own, declared before any such run: a policy keeps its
training robot's bounds (:class:`OnAnotherRobot`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from stairbench.benchmark.conditions import RunSpec, parse_condition
from stairbench.core.spec import DEFAULT_ROBOT, HELD_OUT_GRID, RobotSpec, StairSpec, held_out_stairs, table_one

COLUMNS = ["backend", "reward", "noise", "seed", "test_backend", "set", "stair", "rise", "angle_deg", "metric", "value"]
ROBOT_COLUMNS = [*COLUMNS[:5], "test_robot", *COLUMNS[5:]]  # robots.csv: another robot's rows
METRICS = (
    "return",
    "success",
    "length",
    "progress",
    "instability",
    "instability_chassis",
    "projection",
    "projection_incline",
)


def staircases(grid: int, robot: RobotSpec = DEFAULT_ROBOT) -> list[tuple[str, str, StairSpec]]:
    """(set, name, StairSpec) for every evaluation episode: ``robot``'s Table I first, then its
    held-out grid (both relative to its H_critical)."""
    out = [("table1", name, stair) for name, stair in table_one(robot).items()]
    out += [("held-out", f"h{i}", stair) for i, stair in enumerate(held_out_stairs(grid, robot))]
    return out


class OnAnotherRobot:
    """A policy trained on one robot, driving another with its training robot's bounds.

    The policy's inputs and outputs are physical quantities (metres and radians), so a change of
    robot must not relabel them: the observation is clipped to the training robot's bounds, as it
    always was in training, and the action is read as the flipper angles it meant on the training
    robot (its [psi_min, psi_max]), which the test robot then takes within its own joint range.
    Mapping the normalised action onto the test robot's range instead would turn the default
    robot's level flippers (0 rad, its action -1/3) into a 0.26 rad dive on the Jaguar.
    """

    def __init__(self, policy, trained_on: RobotSpec, task: str, env):
        from stairbench.benchmark.tasks import get_task

        self.policy, self.trained_on, self.env = policy, trained_on, env
        self.obs_lo, self.obs_hi = get_task(task).observation_bounds(trained_on)

    def predict(self, obs, deterministic: bool = True):
        seen = np.clip(obs, self.obs_lo, self.obs_hi).astype(np.float32)
        action, state = self.policy.predict(seen, deterministic=deterministic)
        lo, hi = self.trained_on.psi_min, self.trained_on.psi_max
        angles = lo + (np.clip(action, -1.0, 1.0) + 1.0) * 0.5 * (hi - lo)
        return self.env.angles_to_action(angles), state


def evaluate_policy(
    model, spec: RunSpec, config: dict, test_backends: list[str], test_robot: str | None = None
) -> list[tuple]:
    """Rows of the deterministic ``model`` on every evaluation staircase in each test backend; the
    held-out grid's size is the config's ``evaluation.grid``.  With ``test_robot`` (another robot
    than the run's), on that robot and its staircases, each row with ``test_robot`` after
    ``test_backend`` (:data:`ROBOT_COLUMNS`)."""
    from stairbench.benchmark.learners.protocol import make_env, run_test_episode
    from stairbench.benchmark.tasks import get_task

    c = spec.condition
    metrics = METRICS + get_task(spec.task).metrics
    robot = spec.robot if test_robot is None else test_robot
    rows = []
    for test_backend in test_backends:
        test_spec = RunSpec(test_backend, c, spec.seed, spec.steps, spec.learner, spec.task, robot)
        env = make_env(test_spec, config)
        driver = model
        if test_robot is not None:  # a stored run's config records the robot it was trained on
            driver = OnAnotherRobot(model, RobotSpec.from_config(config["robot"]), spec.task, env)
        where = (test_backend,) if test_robot is None else (test_backend, test_robot)
        try:
            for i, (group, name, stair) in enumerate(staircases(config["evaluation"]["grid"], env.robot)):
                stats = run_test_episode(driver, env, seed=i, stair=stair)
                rows += [
                    (
                        spec.backend,
                        c.reward,
                        c.noise,
                        spec.seed,
                        *where,
                        group,
                        name,
                        stair.rise,
                        float(np.degrees(stair.angle)),
                        m,
                        float(stats[m]),
                    )
                    for m in metrics
                ]
        finally:
            env.close()
    return rows


def to_csv(rows: list[tuple], columns: list[str] = COLUMNS) -> str:
    return pd.DataFrame(rows, columns=columns).to_csv(index=False, float_format="%.17g")


def evaluate_run(run_dir: Path, test_backends: list[str], test_robot: str | None = None) -> list[tuple]:
    """Rows of a stored policy in ``test_backends`` (on ``test_robot``, if given), with the config
    it was trained with."""
    from stairbench.benchmark.store import load_policy, load_run
    from stairbench.benchmark.training import configure_torch

    configure_torch()
    spec, cfg = load_run(run_dir)
    cfg = {**cfg, "evaluation": cfg.get("evaluation", {"grid": HELD_OUT_GRID})}
    return evaluate_policy(load_policy(run_dir), spec, cfg, test_backends, test_robot)


def fill_in(
    root: Path, test_backends: list[str] | None = None, progress: bool = True, replace: bool = False
) -> dict[str, list[str]]:
    """Evaluate every completed run under ``root`` in each of ``test_backends`` (default: every
    registered backend) that its ``evaluation.csv`` lacks; returns run paths by what was done.

    With ``replace``, the rows of ``test_backends`` are evaluated again and replace those the file
    holds: for a backend whose model changed after the runs were made.  A run whose rows of a
    backend came from the committed code of now already counts as replaced, so an interrupted
    replacement resumes too.

    Files are verified first, and each run's new rows are stored with its manifest
    (:func:`stairbench.benchmark.store.add_evaluation`) one run at a time (:func:`each_run`).
    """
    from stairbench import backends
    from stairbench.benchmark.store import add_evaluation, evaluated_by, evaluated_in, scan_tree
    from stairbench.core.provenance import git_state, platform_record, versions

    if replace and not test_backends:
        raise ValueError("replacing evaluations needs the backends whose rows to replace, e.g. --backend dart")
    wanted = list(test_backends or sorted(backends.BACKENDS))
    unknown = [b for b in wanted if b not in backends.BACKENDS]
    if unknown:
        raise ValueError(f"unknown backend(s) {unknown}; valid backends: {sorted(backends.BACKENDS)}")
    tree = scan_tree(root)
    tree.check()
    if not tree.runs:
        raise FileNotFoundError(f"no completed runs under {root}")
    state = {**git_state(), "versions": versions(), "platform": platform_record()}  # once: the same for every run

    def todo_of(manifest: dict) -> list[str]:
        if replace:
            return [b for b in wanted if not evaluated_by(manifest, b, state)]
        return [b for b in wanted if b not in evaluated_in(manifest)]

    def store(run_dir: Path, manifest: dict, todo: list[str]) -> None:
        add_evaluation(run_dir, manifest, to_csv(evaluate_run(run_dir, todo)), todo, replace, state)

    return each_run(tree.runs, tree.manifests, todo_of, store, "evaluate", progress)


def each_run(runs: dict[str, Path], manifests: dict[str, dict], todo_of, store, desc: str, progress: bool):
    """For each run, the test backends ``todo_of(manifest)`` says it lacks, evaluated and stored by
    ``store(run_dir, manifest, todo)`` with its manifest before the next run starts, so that an
    interrupted pass resumes where it stopped; returns run paths by what was done.  A run whose
    policy is refused (:class:`stairbench.benchmark.policies.UnsafePolicy`) is listed under
    ``refused`` with the reason, and the other runs go on."""
    from stairbench.benchmark.policies import UnsafePolicy

    summary: dict[str, list[str]] = {"evaluated": [], "up to date": [], "refused": []}
    for run, run_dir in tqdm(runs.items(), desc=desc, unit="run", disable=not progress):
        manifest = manifests[run]
        todo = todo_of(manifest)
        if not todo:
            summary["up to date"].append(run)
            continue
        try:
            store(run_dir, manifest, todo)
        except UnsafePolicy as err:
            summary["refused"].append(str(err))
            continue
        summary["evaluated"].append(run)
    return summary


def transfer_to_robot(
    root: Path,
    test_robot: str,
    test_backends: list[str] | None = None,
    conditions: list[str] | None = None,
    tasks: list[str] | None = None,
    progress: bool = True,
) -> dict[str, list[str]]:
    """Evaluate every completed run under ``root`` of another robot than ``test_robot`` on it, in
    each of ``test_backends`` (default: the run's own engine), for the runs of ``conditions`` and
    ``tasks`` (default: all) that lack it; rows go to the run's ``robots.csv``
    (:func:`stairbench.benchmark.store.add_robot_evaluation`), one run at a time, so an interrupted
    transfer resumes where it stopped.  Returns run paths by what was done."""
    from stairbench import backends
    from stairbench.benchmark.store import add_robot_evaluation, robot_evaluated, scan_tree
    from stairbench.benchmark.tasks import DEFAULT_TASK, get_task
    from stairbench.core.provenance import git_state, platform_record, versions
    from stairbench.core.robots import DEFAULT_ROBOT_NAME, get_robot

    get_robot(test_robot)
    for task in tasks or []:
        get_task(task)
    if conditions is not None:  # "default" is default-none, as in ``stairbench run``
        conditions = [parse_condition(c).name for c in conditions]
    unknown = [b for b in test_backends or [] if b not in backends.BACKENDS]
    if unknown:
        raise ValueError(f"unknown backend(s) {unknown}; valid backends: {sorted(backends.BACKENDS)}")
    tree = scan_tree(root)
    tree.check()
    state = {**git_state(), "versions": versions(), "platform": platform_record()}
    chosen = {}
    for run, run_dir in tree.runs.items():
        cfg = tree.manifests[run]["config"]
        if (
            cfg.get("robot_name", DEFAULT_ROBOT_NAME) != test_robot
            and (conditions is None or f"{cfg['reward']}-{cfg['noise']}" in conditions)
            and (tasks is None or cfg.get("task", DEFAULT_TASK) in tasks)
        ):
            chosen[run] = run_dir
    if not chosen:
        raise FileNotFoundError(
            f"no completed run under {root} of another robot than {test_robot!r}"
            + (f" with conditions {conditions}" if conditions else "")
            + (f" of tasks {tasks}" if tasks else "")
        )

    def todo_of(manifest: dict) -> list[str]:
        wanted = test_backends or [manifest["config"]["backend"]]
        return [b for b in wanted if (test_robot, b) not in robot_evaluated(manifest)]

    def store(run_dir: Path, manifest: dict, todo: list[str]) -> None:
        rows = to_csv(evaluate_run(run_dir, todo, test_robot), ROBOT_COLUMNS)
        add_robot_evaluation(run_dir, manifest, rows, test_robot, todo, state)

    return each_run(chosen, tree.manifests, todo_of, store, f"on {test_robot}", progress)
