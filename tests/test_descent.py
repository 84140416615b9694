"""Descent: the same staircases descended along +x, in every registered backend."""

import json
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from helpers import FAST_RUN, fixed, run_episode, stairbench

from stairbench.benchmark.conditions import Condition, RunSpec, grid
from stairbench.benchmark.controller import DescentController
from stairbench.benchmark.env import TraversalEnv
from stairbench.benchmark.metrics import footprint_points
from stairbench.benchmark.runner import config_hash, load_config
from stairbench.benchmark.tasks import get_task
from stairbench.benchmark.tasks.descent import GROUND_CONTACT_Z
from stairbench.core.spec import DEFAULT_ROBOT, TABLE_I, Layout, StairSpec
from stairbench.rewards import StepMeasures, make_reward
from stairbench.rewards.descent import K_OMEGA, K_SHOCK, OMEGA_0


def descending(name: str = "medium") -> StairSpec:
    return get_task("descent").stair(TABLE_I[name])


def test_check_env_passes_on_descent(backend_name):
    env = gym.make("StairDescent-v1", backend=backend_name)
    assert env.unwrapped.task.name == "descent"
    check_env(env.unwrapped, skip_render_check=True)


def test_the_first_descent_is_deprecated_for_v1():
    with pytest.raises(gym.error.DeprecatedEnv, match="StairDescent-v1"):
        gym.make("StairDescent-v0")


def test_the_descending_staircase_is_the_ascending_one_mirrored():
    up, down = TABLE_I["medium"], descending()
    n, rise, tread = up.n_steps, up.rise, up.tread
    # nosings met in travel order, from the top one at x = 0 down to the last at the same x as ascent's
    assert down.nosings[0].tolist() == pytest.approx([0.0, n * rise])
    assert down.nosings[-1].tolist() == pytest.approx([up.last_nosing_x, rise])
    assert down.surface_height(-1.0) == pytest.approx(n * rise)
    assert down.surface_height(0.5 * tread) == pytest.approx((n - 1) * rise)
    assert down.surface_height(up.last_nosing_x + 0.1) == 0.0
    for (centre, half), (x, z) in zip(down.boxes(), down.nosings):
        assert centre[0] + half[0] == pytest.approx(x)  # each box ends at its nosing ...
        assert centre[2] + half[2] == pytest.approx(z)  # ... with its top there
        assert centre[0] - half[0] == pytest.approx(-down.landing)
    lay_up, lay_down = Layout(DEFAULT_ROBOT, up), Layout(DEFAULT_ROBOT, down)
    assert (lay_down.start_x, lay_down.goal_x, lay_down.d_max) == (lay_up.start_x, lay_up.goal_x, lay_up.d_max)
    # A' slopes down along +x: a point on the nosings' line has no height over it
    nx, nz = lay_down.incline_normal
    x = 0.37 * up.last_nosing_x
    assert x * nx + (n * rise - x * math.tan(up.angle) - n * rise) * nz == pytest.approx(0.0, abs=1e-12)


def test_the_robot_starts_on_the_upper_landing(backend_name):
    env = TraversalEnv(backend=backend_name, task="descent", stair=TABLE_I["big"])
    obs, info = env.reset(seed=0)
    top = TABLE_I["big"].top_height
    assert info["z"] == pytest.approx(top + DEFAULT_ROBOT.wheel_radius, abs=0.01)
    _, _, terminated, _, info = env.step(np.zeros(2, dtype=np.float32))
    assert not terminated and info["z"] == pytest.approx(top + DEFAULT_ROBOT.wheel_radius, abs=0.01)
    assert obs[1] < 0  # the next nosing is below O


def test_a_flat_robot_on_the_incline_has_no_instability_on_the_way_down(backend_name):
    """Flat flippers descend lying on the nosings: whenever the robot lies along the incline, G is
    at its flat riding height over A' (I ~ 0) and the support polygon is the whole footprint."""
    env = TraversalEnv(backend=backend_name, task="descent", stair=TABLE_I["medium"])
    _, _, infos = run_episode(env, fixed(env, 0.0, 0.0))
    beta = TABLE_I["medium"].angle
    flat = [i for i in infos[1:] if abs(i["pitch"] + beta) < 0.04 and env.layout.on_incline(i["x"])]
    assert flat, "the robot never lay along the incline"
    assert max(i["instability"] for i in flat) < 0.03
    assert min(i["projection"] for i in flat) > 0.95
    assert infos[-1]["success"]


@pytest.mark.parametrize("stair", sorted(TABLE_I))
def test_the_scripted_rule_descends_every_table_one_staircase(backend_name, stair):
    env = TraversalEnv(backend=backend_name, task="descent", stair=TABLE_I[stair])
    controller = DescentController()
    _, rewards, infos = run_episode(env, lambda obs: controller(obs, env))
    final = infos[-1]
    assert final["success"] and not final["tipped_over"], f"stopped at progress {final['progress']:.2f}"
    # off the staircase: every axle line past the last riser, the lowest at a wheel's height over the ground
    riser = env.layout.stair.last_nosing_x
    chassis, (front, rear) = env.backend.chassis_pose(), env.backend.flipper_poses()
    axles = footprint_points(DEFAULT_ROBOT, chassis, front, rear)
    assert axles[:, 0].min() > riser and axles[:, 2].min() < DEFAULT_ROBOT.wheel_radius + 0.02
    # and resting on the ground: every contact point of the robot past the last riser, at ground height
    # (DART reports its contacts at the deepest point of a penetration, up to 3 cm below the surface)
    contacts = env.backend.contacts().points
    assert len(contacts) and (contacts[:, 0] > riser).all()
    assert ((contacts[:, 2] < GROUND_CONTACT_Z) & (contacts[:, 2] > -0.03)).all()
    assert abs(final["pitch_rate"]) < 0.5
    assert rewards.sum() == pytest.approx(1.0, abs=1e-9)
    stats = final["episode_stats"]
    # the episode's peak is the largest IMU sample, so no control step's last sample exceeds it
    assert stats["peak_pitch_rate"] >= max(abs(i["pitch_rate"]) for i in infos) > 0.5
    assert all(i["pitch_rate_peak"] >= i["pitch_rate_mean"] - 1e-12 for i in infos)
    assert 0 < stats["peak_vertical_accel"] < 1000


def test_the_pitch_rate_rises_as_the_robot_tips_over_the_top_nosing():
    """A physical check of the substep reading: cruising on the landing (after the first step's
    start, when the tracks take up the load) the robot does not pitch; crossing the top nosing it
    pitches nose down (d(pitch)/dt < 0) by more than 1 rad/s."""
    env = TraversalEnv(backend="mujoco", task="descent", stair=TABLE_I["medium"])
    _, _, infos = run_episode(env, fixed(env, 0.0, 0.0))
    cruising = [i for i in infos[2:] if i["x"] < -0.2]
    assert len(cruising) >= 3 and max(i["pitch_rate_peak"] for i in cruising) < 0.05
    assert min(i["pitch_rate"] for i in infos) < -1.0
    assert min(i["pitch"] for i in infos) == pytest.approx(-TABLE_I["medium"].angle, abs=0.1)


def test_the_pitch_rate_reward_charges_the_incline_and_the_tip_over():
    reward = make_reward("pitch-rate")
    on = reward(StepMeasures(0.01, 0.0, 1.0, True, pitch_rate=2.0))
    assert on == {"progress": 0.01, "pitch_rate": pytest.approx(-2.0 * K_OMEGA), "tip_over": 0.0}
    off = reward(StepMeasures(0.01, 0.0, 1.0, False, pitch_rate=2.0))
    assert off["pitch_rate"] == 0.0
    assert reward(StepMeasures(0.0, 0.0, 1.0, False, tipped_over=True))["tip_over"] == -1.0


def test_the_shock_reward_charges_the_peak_above_its_threshold_everywhere():
    reward = make_reward("shock")
    below = reward(StepMeasures(0.01, 0.0, 1.0, True, pitch_rate=0.2, peak_pitch=OMEGA_0 - 0.1))
    assert below == {"progress": 0.01, "shock": 0.0, "tip_over": 0.0}
    # off the incline too (the last drop), and growing with the square of the excess
    one, two = (reward(StepMeasures(0.0, 0.0, 1.0, False, peak_pitch=OMEGA_0 + e))["shock"] for e in (1.0, 2.0))
    assert one == pytest.approx(-K_SHOCK) and two == pytest.approx(4 * one)
    assert reward(StepMeasures(0.0, 0.0, 1.0, False, tipped_over=True))["tip_over"] == -1.0


def test_the_env_reports_the_pitch_rate_terms_it_pays(backend_name):
    env = TraversalEnv(backend=backend_name, task="descent", reward="pitch-rate", stair=TABLE_I["small"])
    _, rewards, infos = run_episode(env, fixed(env, 0.0, 0.0))
    paid = [i["reward_pitch_rate"] for i in infos[1:]]
    assert min(paid) < 0
    for info, r in zip(infos[1:], rewards):
        assert r == pytest.approx(info["reward_progress"] + info["reward_pitch_rate"] + info["reward_tip_over"])
        if info["reward_pitch_rate"]:
            assert info["reward_pitch_rate"] == pytest.approx(-K_OMEGA * info["pitch_rate_mean"])


def test_the_same_seed_gives_the_same_descent():
    def episode():
        env = TraversalEnv(backend="mujoco", task="descent", noise="high")
        rng = np.random.default_rng(3)
        obs, _ = env.reset(seed=5)
        out = [obs]
        while True:
            obs, r, terminated, truncated, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
            out.append(np.append(obs, [r, info["pitch_rate_peak"]]))
            if terminated or truncated:
                return np.concatenate(out)

    assert np.array_equal(episode(), episode())


def test_a_descent_run_has_its_task_in_its_path_config_and_hash():
    config = load_config()
    up = RunSpec("mujoco", Condition("default"), 0, 10_000)
    down = RunSpec("mujoco", Condition("default"), 0, 10_000, task="descent")
    assert down.relpath == "descent/mujoco/default-none/seed0" and up.relpath == "mujoco/default-none/seed0"
    assert "task" not in config.payload(up) and config.payload(down)["task"] == "descent"
    assert config_hash(config.payload(up)) != config_hash(config.payload(down))
    assert [s.condition.name for s in grid(["mujoco"], ["paper"], 1, task="descent")][-2:] == [
        "pitch-rate-none",
        "shock-none",
    ]
    assert len(grid(["mujoco"], ["paper"], 1)) == 6


def test_the_ascent_config_hash_is_the_stored_baselines():
    """Descent joined the task without moving ascent: the stored seed-0 baseline's hash is today's."""
    from pathlib import Path

    manifest = json.loads(
        (
            Path(__file__).parents[1] / "results" / "baselines" / "mujoco" / "default-none" / "seed0" / "manifest.json"
        ).read_text()
    )
    assert "task" not in manifest["config"]
    assert (
        config_hash(load_config("ppo2").payload(RunSpec("mujoco", Condition("default"), 0, 10_000)))
        == manifest["config_hash"]
    )


def test_a_descent_run_is_stored_with_its_task_and_its_shocks(tmp_path):
    out = tmp_path / "runs"
    stairbench("run", *FAST_RUN, "--task", "descent", "--conditions", "pitch-rate", "--out", str(out))
    run = out / "descent" / "mujoco" / "pitch-rate-none" / "seed0"
    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["status"] == "completed" and manifest["env_id"] == "StairDescent-v1"
    assert manifest["task"] == "descent" and manifest["config"]["task"] == "descent"
    import pandas as pd

    metrics = pd.read_csv(run / "metrics.csv")
    peaks = metrics[(metrics.metric == "peak_pitch_rate") & (metrics.phase == "test")]
    assert len(peaks) and (peaks.value > 0.5).all()
    evaluation = pd.read_csv(run / "evaluation.csv")
    assert {"peak_pitch_rate", "peak_vertical_accel", "tipped_over"} <= set(evaluation.metric)
    assert (evaluation[evaluation.metric == "success"].value == 1).all()  # the task's distance is easy
    gif = tmp_path / "down.gif"
    text = " ".join(stairbench("render", str(run), "--stair", "small", "--out", str(gif)).stdout.split())
    assert "success True" in text and gif.stat().st_size > 0


def test_the_shock_reward_ranks_fixed_postures_as_their_peaks_do(backend_name):
    """The declared check of ``shock`` (docs/descent-preregistration.md) on a 3 x 3 corner-and-middle
    subset of the posture grid and tuning staircase 0: postures with higher shocks earn less,
    Spearman rho <= -0.8 (the stored calibration runs all 25 on 30 staircases)."""
    from scipy.stats import spearmanr

    from stairbench.benchmark.calibrate import Episode, fixed_posture, run

    env = TraversalEnv(backend=backend_name, task="descent", reward="shock")
    angles = np.linspace(DEFAULT_ROBOT.psi_min, DEFAULT_ROBOT.psi_max, 3)
    returns, peaks = [], []
    for front in angles:
        for rear in angles:
            stats = [
                run(env, Episode("postures", "tuning", 0, None, seed, fixed_posture(front, rear)), {}) for seed in (0,)
            ]
            returns.append(np.mean([s["return"] for s in stats]))
            peaks.append(np.mean([s["peak_pitch_rate"] for s in stats]))
    env.close()
    assert np.ptp(peaks) > 1.0  # the postures differ in their shocks
    assert spearmanr(returns, peaks).statistic <= -0.8


def test_the_registered_constants_are_what_the_declared_rules_chose():
    """The stored MuJoCo calibration (results/calibration/mujoco-descent_rewards.csv) applied the
    quarter rule and the ranking rule; the registered constants are its choices."""
    from pathlib import Path

    import pandas as pd

    rules = pd.read_csv(Path(__file__).parents[1] / "results" / "calibration" / "mujoco-descent_rewards.csv")
    chosen = rules[rules["chosen by the rule"]].iloc[0]
    assert (chosen.omega_0, chosen["K by the rule"]) == (OMEGA_0, K_SHOCK)
    assert chosen["rho at the registered K"] <= -0.8
    assert rules[rules.reward == "pitch-rate"].iloc[0]["K by the rule"] == K_OMEGA
    # the check in every engine, at the registered constants
    for engine in ("mujoco", "pybullet", "dart"):
        stored = pd.read_csv(Path(__file__).parents[1] / "results" / "calibration" / f"{engine}-descent_rewards.csv")
        registered = stored[(stored.reward == "shock") & (stored.omega_0 == OMEGA_0)].iloc[0]
        assert registered["registered K"] == K_SHOCK and registered["rho at the registered K"] <= -0.8, engine
