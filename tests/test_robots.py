"""The robot registry: named presets, the Jaguar from its authors' model, a robot added by a plugin,
and the default robot's runs unchanged.  (Each engine's model of each robot: test_models.py.)"""

import dataclasses
import json
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from helpers import FAST_RUN, run_episode, scripted, stairbench
from test_plugins import plugin_file

from stairbench.benchmark.conditions import Condition, RunSpec
from stairbench.benchmark.runner import config_hash, load_config
from stairbench.core.robots import DEFAULT_ROBOT_NAME, ROBOTS, get_robot, register_robot
from stairbench.core.spec import ADDED_FIELDS, DEFAULT_ROBOT, RobotSpec, table_one

JAGUAR = get_robot("jaguar")
ABSOLEM = get_robot("absolem")


@pytest.mark.parametrize("robot", ["jaguar", "absolem"])
@pytest.mark.parametrize("env_id", ["StairClimb-v1", "StairDescent-v1"])
def test_check_env_passes_on_each_of_the_follow_ups_robots(backend_name, env_id, robot):
    env = gym.make(env_id, backend=backend_name, robot=robot)
    assert env.unwrapped.robot == get_robot(robot)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_the_jaguar_holds_every_figure_taken_from_jag_urdf():
    """gwaxG/robot_ws, simulation/models/jag.urdf: the spec's form holds each figure as read, none
    bent to fit (the flippers outboard of the tracks, the hull longer than the tracks)."""
    j = JAGUAR
    assert (j.track_length, j.wheel_radius, j.track_width, j.main_track_y) == pytest.approx((0.46, 0.09, 0.06, 0.245))
    assert (j.flipper_length, j.flipper_tip_radius, j.flipper_track_width) == pytest.approx((0.23, 0.035, 0.06))
    assert j.flipper_track_y == pytest.approx(0.315) and j.hull == (0.55, 0.37, 0.135) and j.hull_z == 0.0
    assert j.total_mass == pytest.approx(18.2)  # 10.14 + 2 x 3.03 + 4 x 0.5, without the arm
    # the file's track and flipper masses, each with its wheels' share
    assert j.chassis_mass + len(j.main_wheel_x) * j.axle_mass == pytest.approx(10.14 + 2 * 3.03)
    assert j.flipper_mass + len(j.flipper_wheel_s) * j.axle_mass == pytest.approx(2 * 0.5)
    assert (j.psi_min, j.psi_max) == pytest.approx((-math.pi / 4, math.pi / 4))  # the real robot's +-pi/4
    assert j.track_notch_depth < DEFAULT_ROBOT.track_notch_depth  # the declared wheel-spacing rule
    # Table I and the generator follow the robot's H_critical = h + d sin(pi/4)
    assert j.h_critical == pytest.approx(0.18 + 0.23 * math.sin(math.pi / 4))
    assert table_one(j)["big"].rise == pytest.approx(0.8 * j.h_critical)
    assert table_one(j)["small"].rise == pytest.approx(0.5 * j.h_critical)


def test_absolem_holds_every_figure_taken_from_nifti_robot_urdf():
    """gwaxG/robot_ws, nifti_robot_description/urdf/nifti_robot.urdf: front and rear flipper pairs of
    their own widths and tip wheels, the hull behind the axles' midpoint with its mass apart from
    its box, the file's link masses."""
    a = ABSOLEM
    assert (a.track_length, a.wheel_radius, a.track_width) == pytest.approx((0.50, 0.09047, 0.09728))
    assert a.main_track_y == pytest.approx(0.1985, abs=1e-4)
    assert (a.flipper_width_of("front"), a.tip_radius_of("front"), a.flipper_track_y_of("front")) == pytest.approx(
        (0.08681, 0.058, 0.2535)
    )
    assert (a.flipper_width_of("rear"), a.tip_radius_of("rear"), a.flipper_track_y_of("rear")) == pytest.approx(
        (0.04981, 0.029, 0.272)
    )
    assert a.hull == (0.50017, 0.24093, 0.139) and (a.hull_x, a.hull_z) == pytest.approx((-0.122, 0.118 - 0.01855))
    assert a.total_mass == pytest.approx(29.36)
    # each of the file's links keeps its mass: the tracks and the fixed parts in the hull and the
    # main axles, each flipper pair with its own axles
    assert a.chassis_mass + len(a.main_wheel_x) * a.axle_mass == pytest.approx(14.24 + 2 * 6.06)
    assert a.flipper_mass + len(a.flipper_wheel_s) * a.flipper_wheel_mass == pytest.approx(2 * 0.75)
    assert a.chassis_mass / a.axle_mass <= DEFAULT_ROBOT.chassis_mass / DEFAULT_ROBOT.axle_mass
    assert a.track_notch_depth < DEFAULT_ROBOT.track_notch_depth  # the declared wheel-spacing rule
    assert a.h_critical == pytest.approx(DEFAULT_ROBOT.h_critical, abs=2e-3)  # the paper's staircases, to 2 mm


def test_the_scripted_rule_climbs_the_jaguar_up_its_big_staircase(backend_name):
    """A physical outcome, in every engine: the Jaguar reaches the landing of its own big staircase
    (0.274 m rises) under the default robot's scripted rule, unchanged."""
    from stairbench.benchmark.env import TraversalEnv

    env = TraversalEnv(backend=backend_name, robot="jaguar", stair=table_one(JAGUAR)["big"])
    *_, infos = run_episode(env, scripted(env))
    assert infos[-1]["episode_stats"]["success"] == 1.0
    assert env.backend.chassis_pose().pos[2] > table_one(JAGUAR)["big"].top_height
    env.close()


def test_an_unknown_robot_names_the_valid_ones():
    with pytest.raises(ValueError, match="unknown robot 'nao'; valid robots: absolem, default, jaguar"):
        gym.make("StairClimb-v1", backend="mujoco", robot="nao")
    out = stairbench("play", "--robot", "nao", check=False)
    assert out.returncode != 0 and "valid robots: absolem, default, jaguar" in out.stdout + out.stderr


def test_a_robot_may_not_take_a_tasks_name_or_a_second_spec():
    with pytest.raises(ValueError, match="registered twice"):
        register_robot("jaguar", dataclasses.replace(JAGUAR, track_speed=0.5))
    register_robot("descent", JAGUAR)
    try:
        with pytest.raises(ValueError, match="has a task's name"):
            _ = RunSpec("mujoco", Condition("default"), 0, 128, robot="descent").relpath
    finally:
        del ROBOTS["descent"]


def test_the_default_robots_hash_is_unchanged_and_another_robot_is_named_in_its_own():
    """The fields the second robot added leave the default robot's hashed payload as it was (the
    stored runs' hashes: test_integrity.py); a run of another robot names it in its hash, path and
    manifest."""
    config = load_config("ppo2")
    default = RunSpec("mujoco", Condition("default"), 0, 10_000)
    payload = config.payload(default)
    assert set(ADDED_FIELDS).isdisjoint(payload["robot"]) and "robot_name" not in payload
    assert payload["robot"] == {k: v for k, v in dataclasses.asdict(DEFAULT_ROBOT).items() if k not in ADDED_FIELDS}
    jaguar = dataclasses.replace(default, robot="jaguar")
    assert jaguar.relpath == "jaguar/mujoco/default-none/seed0" and default.relpath == "mujoco/default-none/seed0"
    other = config.payload(jaguar)
    assert other["robot_name"] == "jaguar" and other["robot"]["hull"] == (0.55, 0.37, 0.135)
    assert config_hash(other) != config_hash(payload)
    descent = RunSpec("mujoco", Condition("default"), 0, 10_000, task="descent", robot="jaguar")
    assert descent.relpath == "descent/jaguar/mujoco/default-none/seed0"


FILE_ROBOT = """
    from stairbench.core.robots import register_robot
    from stairbench.core.spec import RobotSpec

    register_robot("long-flippers", RobotSpec(flipper_length=0.40, chassis_mass=16.0))
"""


def test_a_robot_added_by_a_plugin_trains_through_the_cli(tmp_path):
    """A robot is one registered RobotSpec: from a plugin file, the CLI lists it, plays it and trains
    it under its own path, with its figures in the run's hashed config."""
    plugin = plugin_file(tmp_path, "long_flippers", FILE_ROBOT)
    listed = stairbench("list", "--plugin", str(plugin), "--backend", "mujoco").stdout
    assert "long-flippers" in listed
    out = tmp_path / "runs"
    stairbench("run", "--plugin", str(plugin), "--robot", "long-flippers", *FAST_RUN, "--conditions", "default",
               "--out", str(out))  # fmt: skip
    run = out / "long-flippers/mujoco/default-none/seed0"
    m = json.loads((run / "manifest.json").read_text())
    assert m["status"] == "completed" and m["config"]["robot_name"] == "long-flippers"
    assert m["config"]["robot"]["flipper_length"] == 0.40
    long = RobotSpec(flipper_length=0.40, chassis_mass=16.0)
    assert m["config"]["robot"] == json.loads(json.dumps(long.hash_fields()))
    # its final policy was evaluated on its own Table I, relative to its H_critical
    import pandas as pd

    evaluated = pd.read_csv(run / "evaluation.csv")
    big = evaluated[(evaluated.set == "table1") & (evaluated.stair == "big")].rise.unique()
    assert big == pytest.approx([0.8 * long.h_critical]) and big[0] > table_one(DEFAULT_ROBOT)["big"].rise
    played = stairbench("play", "--plugin", str(plugin), "--robot", "long-flippers", "--stair", "small", check=False)
    assert "robot long-flippers" in played.stdout and "outcome:" in played.stdout


def test_the_default_robot_is_registered_as_default():
    assert DEFAULT_ROBOT_NAME == "default" and get_robot("default") is DEFAULT_ROBOT


@pytest.mark.parametrize(
    "fields, message",
    [
        ({"hull": [0.5, 0.1, 0.1]}, "must be None or a tuple"),
        ({"hull": (0.5, -0.1, 0.1)}, "must be None or a tuple"),
        ({"hull": (0.5, 0.3, 0.1)}, "must fit between the main tracks' inner edges, 0.160 m apart"),
        ({"track_gap": -0.01}, "track_gap must be a finite number >= 0"),
    ],
)
def test_a_hull_or_gap_the_robot_cannot_have_is_refused_naming_it(fields, message):
    with pytest.raises(ValueError, match=message):
        RobotSpec(**fields)


def test_each_robots_calibration_files_have_their_own_names_and_the_defaults_keep_theirs():
    from stairbench.benchmark.tasks import calibration_stem

    assert calibration_stem("mujoco") == "mujoco" and calibration_stem("dart", "descent") == "dart-descent"
    assert calibration_stem("mujoco", robot="jaguar") == "mujoco-jaguar"
    assert calibration_stem("pybullet", "descent", "jaguar", "sac") == "pybullet-descent-jaguar-sac"


class FixedAction:
    """A policy that always asks for one normalised action; it records what it was shown."""

    def __init__(self, action):
        self.action, self.seen = np.asarray(action, dtype=np.float32), None

    def predict(self, obs, deterministic=True):
        self.seen = obs
        return self.action, None


def test_a_policy_on_another_robot_keeps_its_training_robots_bounds():
    """The default robot's normalised action 0 means 0.39 rad on it; on the Jaguar the same policy
    still asks 0.39 rad (not the Jaguar's own mid-range, 0 rad), and a demand beyond the Jaguar's
    joint range ends at its limit.  The observation it is shown stays within its own bounds."""
    from stairbench.benchmark.env import TraversalEnv
    from stairbench.benchmark.evaluation import OnAnotherRobot
    from stairbench.benchmark.tasks.ascent import observation_bounds

    env = TraversalEnv(backend="mujoco", robot="jaguar")
    middle = FixedAction([0.0, 1.0])
    driver = OnAnotherRobot(middle, DEFAULT_ROBOT, "ascent", env)
    action, _ = driver.predict(np.array([0.5, 0.1, -1.5, 1.5], dtype=np.float32))
    meant = (DEFAULT_ROBOT.psi_min + DEFAULT_ROBOT.psi_max) / 2
    assert env.action_to_angles(action)[0] == pytest.approx(meant, abs=1e-6)
    assert env.action_to_angles(action)[1] == pytest.approx(JAGUAR.psi_max)  # pi/2 asked, pi/4 reached
    lo, hi = observation_bounds(DEFAULT_ROBOT)
    assert np.all(middle.seen >= lo.astype(np.float32)) and np.all(middle.seen <= hi.astype(np.float32))
    assert middle.seen[2] == pytest.approx(DEFAULT_ROBOT.phi_min)
    env.close()


def test_each_robots_policies_are_evaluated_on_the_other_and_analysed_as_transfer(tmp_path):
    """Cross-robot transfer: an Absolem run and a Jaguar run, each evaluated on the other
    robot's own staircases (one direction through the CLI); robots.csv is verified with the run,
    evaluation.csv keeps its bytes, a second pass finds nothing to do, and the analysis writes the
    transfer table, its claims and the every-robot grid."""
    import pandas as pd

    from stairbench.analysis.pipeline import analyze
    from stairbench.benchmark.evaluation import transfer_to_robot
    from stairbench.benchmark.runner import LocalExecutor, sweep
    from stairbench.benchmark.store import load_policy, scan_tree

    out = tmp_path / "runs"
    config = load_config().with_evaluation(grid=2, backends=["mujoco"])
    specs = [RunSpec("mujoco", Condition("default", "none"), 0, 128, robot=r) for r in ("absolem", "jaguar")]
    assert len(sweep(specs, out, config, LocalExecutor(1), progress=False)["completed"]) == 2
    absolem_run, jaguar_run = out / specs[0].relpath, out / specs[1].relpath
    load_policy(jaguar_run)  # a stored Jaguar policy is rebuilt from its config (its hull a JSON list)
    before = (absolem_run / "evaluation.csv").read_bytes()
    stairbench("evaluate", str(out), "--robot", "jaguar")
    transfer_to_robot(out, "absolem", conditions=["default"], progress=False)  # default-none, as run reads it
    with pytest.raises(ValueError, match="no registered reward begins it"):
        transfer_to_robot(out, "absolem", conditions=["speed"], progress=False)
    assert transfer_to_robot(out, "jaguar", progress=False)["up to date"] == [specs[0].relpath]
    assert (absolem_run / "evaluation.csv").read_bytes() == before
    tree = scan_tree(out)
    assert not tree.damaged and len(tree.runs) == 2
    on_jaguar, on_absolem = pd.read_csv(absolem_run / "robots.csv"), pd.read_csv(jaguar_run / "robots.csv")
    assert set(on_jaguar.test_robot) == {"jaguar"} and set(on_absolem.test_robot) == {"absolem"}

    def big(rows):
        return rows[(rows.set == "table1") & (rows.stair == "big")].rise.unique()

    assert big(on_jaguar) == pytest.approx([table_one(JAGUAR)["big"].rise])  # the test robot's staircases
    assert big(on_absolem) == pytest.approx([table_one(ABSOLEM)["big"].rise])
    report = tmp_path / "report"
    (tmp_path / "sb3").mkdir()
    analyze(out, report, allow_incomplete=True, variants={"sb3": tmp_path / "sb3"}, figures=False)
    assert "variant trees" not in (report / "absolem/REPORT.md").read_text()  # sb3 has no Absolem runs
    transfer = pd.read_csv(report / "cross-robot/transfer.csv")
    assert set(zip(transfer.test_robot, transfer.policy_robot)) == {
        ("absolem", "absolem"), ("absolem", "jaguar"), ("jaguar", "jaguar"), ("jaguar", "absolem")
    }  # fmt: skip
    claims = pd.read_csv(report / "cross-robot/claims.csv")
    assert len(claims) == 8 and set(claims.robot) == {"absolem", "jaguar"}
    assert any("follow-up: 39 vs 51 steps" in d for d in claims.detail)
    assert any("follow-up: 47 vs 80 steps" in d for d in claims.detail)
    text = (report / "REPORT.md").read_text()
    assert "## ascent: every robot" in text and "mujoco jaguar ppo2" in text
    for robot, spec in (("absolem", ABSOLEM), ("jaguar", JAGUAR)):  # each report's Table I is its robot's
        table = pd.read_csv(report / robot / "tables/table1_staircases.csv").set_index("type")
        assert table.loc["big", "rise [m]"] == pytest.approx(table_one(spec)["big"].rise, abs=1e-4)


def transfer_stairs(lengths: dict[str, dict[str, float]], spread: float = 1.0):
    """Per-staircase rows of 10 runs per policy's robot on the Jaguar's Table I, written by hand:
    ``lengths[robot][stair]`` is the episode length where that robot's policy climbs the staircase
    (absent: it does not climb it), with the runs spread about it."""
    import pandas as pd

    rng = np.random.default_rng(0)
    rows = [
        {"robot": robot, "test_robot": "jaguar", "backend": "mujoco", "reward": "default", "noise": "none",
         "seed": seed, "set": "table1", "stair": stair, "success": float(stair in climbs), "progress": 1.0,
         "length": climbs.get(stair, 100.0)}
        for robot, climbs in lengths.items()
        for seed in range(10)
        for stair in ("small", "medium", "big")
    ]  # fmt: skip
    stairs = pd.DataFrame(rows)
    stairs["length"] += spread * rng.normal(size=len(stairs))
    stairs["climbed"] = stairs.length.where(stairs.success > 0.5)
    return stairs


@pytest.mark.parametrize("own_steps, verdict", [(39.0, "holds"), (60.0, "contradicted"), (51.0, "uninformative")])
def test_the_transfer_claim_holds_when_a_robot_climbs_faster_with_its_own_policy(own_steps, verdict):
    """Per-run steps to climb, no engine: the Jaguar's own runs against Absolem's on the Jaguar
    (51 steps, as the follow-up's); the run is the unit, each side resampled apart."""
    from stairbench.analysis import robots as cross_robot

    every = ("small", "medium", "big")
    spread = 0.0 if verdict == "uninformative" else 1.0  # no spread: the same steps in every run on both sides
    stairs = transfer_stairs({"jaguar": dict.fromkeys(every, own_steps), "absolem": dict.fromkeys(every, 51.0)},
                             spread)  # fmt: skip
    claims = cross_robot.claims(stairs, "ascent").set_index("claim")
    row = claims.loc["own-policy-fewer-steps-jaguar-vs-absolem-table1"]
    assert row["runs"] == 10 and row["verdict"] == verdict and "follow-up: 39 vs 51 steps" in row["detail"]
    assert claims.loc["own-policy-fewer-steps-jaguar-vs-absolem-table1-by-staircase", "verdict"] == verdict


def test_the_transfer_claim_is_read_again_staircase_by_staircase():
    """A policy that climbs only the easy staircase looks faster over what it climbed; on the
    staircase both climb, the own policy is faster."""
    from stairbench.analysis import robots as cross_robot

    stairs = transfer_stairs({"jaguar": {"small": 30.0, "medium": 40.0, "big": 50.0}, "absolem": {"small": 35.0}})
    verdicts = cross_robot.claims(stairs, "ascent").set_index("claim").verdict
    assert verdicts["own-policy-fewer-steps-jaguar-vs-absolem-table1"] == "contradicted"  # 40 vs 35
    assert verdicts["own-policy-fewer-steps-jaguar-vs-absolem-table1-by-staircase"] == "holds"  # 30 vs 35


def test_the_rule_search_keeps_the_most_climbs_then_the_shortest_then_the_nearest_to_the_default():
    """The declared order, on rows written by hand (no physics): climbs first, then the mean length
    over the staircases climbed, then the number of values away from the default rule's."""
    import pandas as pd

    from stairbench.benchmark.controller import AscentController
    from stairbench.benchmark.rule_search import ranked

    default = dataclasses.asdict(AscentController())
    near = {**default, "rear_rest": 0.3}
    far = {**default, "rear_rest": 0.3, "front_mount": 1.1}
    rows = [
        {"rule": rule, **values, "seed": seed, "success": climbed, "length": length}
        for rule, values, outcomes in (
            (0, far, [(True, 40), (True, 40), (False, 100)]),  # 2 climbs in 40
            (1, near, [(True, 40), (True, 40), (False, 100)]),  # the same, nearer the default
            (2, default, [(True, 30), (False, 100), (False, 100)]),  # fewer climbs, however short
            (3, far, [(True, 50), (True, 30), (False, 100)]),  # 2 climbs in 40 too: far, so after 1
            (4, near, [(True, 35), (True, 35), (False, 20)]),  # 2 climbs in 35: first
        )
        for seed, (climbed, length) in enumerate(outcomes)
    ]
    assert list(ranked(pd.DataFrame(rows)).index) == [4, 1, 0, 3, 2]


def test_absolem_has_an_ascent_rule_of_its_own_and_every_other_robot_the_defaults():
    from stairbench.benchmark.controller import AscentController, ascent_rule
    from stairbench.benchmark.tasks import get_task

    assert get_task("ascent").scripted(ABSOLEM) == AscentController(front_rest=0.0, rear_rest=-0.3)
    for robot in (DEFAULT_ROBOT, JAGUAR, dataclasses.replace(DEFAULT_ROBOT, chassis_mass=19.0)):
        assert ascent_rule(robot) == AscentController()


def test_absolems_own_rule_climbs_its_medium_staircase_in_mujoco_where_the_defaults_sticks():
    """A physical outcome in the engine the rule was chosen in: Absolem reaches the landing of its
    medium staircase under its own rule, and stalls on it under the default robot's."""
    from stairbench.benchmark.controller import AscentController
    from stairbench.benchmark.env import TraversalEnv

    stair = table_one(ABSOLEM)["medium"]
    env = TraversalEnv(backend="mujoco", robot="absolem", stair=stair)
    *_, infos = run_episode(env, scripted(env))
    assert infos[-1]["episode_stats"]["success"] == 1.0 and env.backend.chassis_pose().pos[2] > stair.top_height
    default = AscentController()
    *_, infos = run_episode(env, lambda obs: default(obs, env))
    assert infos[-1]["episode_stats"]["success"] == 0.0 and infos[-1]["stuck"]
    env.close()
