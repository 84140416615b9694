"""The task's difficulty in every backend: untrained and fixed policies fail, flipper control climbs.

One calibration per backend (``stairbench.benchmark.calibrate``, 30 generator staircases) serves every test
here.  The anchors are the paper's and are declared in REPRODUCE.md ("Calibration"); the figures on
these 30 staircases were measured beside the 100 of `stairbench calibrate` (MuJoCo: return 0.555,
success 4 of 30; PyBullet: 0.440, 3 of 30).
"""

import math

import numpy as np
import pandas as pd
import pytest
from helpers import ALL_BACKENDS

from stairbench.benchmark.calibrate import calibrate, summarise
from stairbench.benchmark.env import TraversalEnv
from stairbench.cli import main
from stairbench.core.spec import DEFAULT_ROBOT, TABLE_I

EPISODES = 30


# DART's calibration takes about 1¾ minutes and PyBullet's about one: `make test-all` runs them.
# `make test` calibrates MuJoCo; the code is the same for every engine, and each engine's own
# physics (its climbs, its agreement with MuJoCo, a whole run) is tested in `make test` elsewhere.
SLOW = {"dart", "pybullet"}


@pytest.fixture(
    scope="module", params=[pytest.param(b, marks=pytest.mark.slow) if b in SLOW else b for b in ALL_BACKENDS]
)
def calibration(request):
    rows = calibrate(request.param, episodes=EPISODES, seed=0, progress=False, tuning=False)
    summary = summarise(rows).set_index(["probe", "stair"])
    return request.param, rows, summary


def test_the_untrained_policy_returns_about_half_and_rarely_climbs(calibration):
    _, _, summary = calibration
    untrained = summary.loc[("untrained", "generator")]
    assert untrained.episodes == EPISODES
    assert 0.4 <= untrained["return"] <= 0.6
    assert untrained.success <= 0.15


def test_the_mid_range_posture_climbs_nothing(calibration):
    _, _, summary = calibration
    assert summary.loc[("mid-posture", "generator")].successes == 0


def test_no_fixed_posture_climbs_the_big_staircase_or_every_staircase(calibration):
    _, rows, summary = calibration
    assert summary.loc[("postures", "big")].successes == 0
    ok = rows[(rows.probe == "postures") & (rows.metric == "success") & (rows.value == 1.0)]
    climbed = [set(ok[ok.stair == name].episode) for name in TABLE_I]
    assert set.intersection(*climbed) == set()


def test_the_scripted_controller_climbs_table_one_and_the_held_out_grid(calibration):
    _, _, summary = calibration
    for name in TABLE_I:
        line = summary.loc[("scripted", name)]
        assert line.successes == 1, name
        assert 25 <= line.length <= 55, f"{name}: {line.length} control steps (paper: about 40)"
    assert summary.loc[("scripted", "held-out")].success == 1.0


def test_the_flipper_speed_limit_and_track_speed_are_what_the_spec_says(backend_name):
    """Read back from the simulation: a flipper commanded across its range takes the time its gear
    limit allows, within 7%: MuJoCo ramps the servo setpoint, so a lagging joint may briefly catch
    up faster, and Bullet's iterative solver meets maxVelocity only approximately against the
    reaction of the flipper's own driven wheels (measured 5% over).  On flat ground the robot
    drives at track_speed."""
    env = TraversalEnv(backend=backend_name, stair=TABLE_I["big"])
    env.reset(seed=0)
    period, limit, target = env.backend.control_period, DEFAULT_ROBOT.flipper_speed_max, DEFAULT_ROBOT.psi_max
    angles, xs = [env.backend.flipper_angles()[0]], [env.backend.chassis_pose().pos[0]]
    raised = env.angles_to_action(np.array([target, 0.0]))
    while angles[-1] < target - 0.05 and len(angles) < 20:
        env.step(raised)
        angles.append(env.backend.flipper_angles()[0])
        xs.append(env.backend.chassis_pose().pos[0])
    sweep_time = (len(angles) - 1) * period
    assert angles[-1] >= target - 0.05
    assert (angles[-1] - angles[0]) / sweep_time <= 1.07 * limit
    assert sweep_time <= (target - angles[0]) / limit + 2 * period
    speed = (xs[2] - xs[1]) / period  # flat ground: the flipper tip reaches the riser only after 0.8 s
    assert speed == pytest.approx(DEFAULT_ROBOT.track_speed, rel=0.05)


def test_calibrate_command_prints_the_figures_and_writes_tidy_rows(tmp_path, capsys):
    out = tmp_path / "cal.csv"
    assert main(["calibrate", "--backend", "mujoco", "--episodes", "2", "--no-tuning", "--out", str(out)]) == 0
    rows = pd.read_csv(out)
    assert list(rows.columns) == ["backend", "probe", "stair", "episode", "metric", "value"]
    assert set(rows.probe) == {"untrained", "mid-posture", "scripted", "postures"}
    assert rows[rows.probe == "untrained"].episode.nunique() == 2
    assert rows[rows.probe == "postures"].episode.nunique() == 25
    summary = pd.read_csv(tmp_path / "cal_summary.csv")
    assert math.isclose(summary[summary.probe == "scripted"].success.min(), 1.0)
    assert (summary.success_lo <= summary.success).all() and (summary.success <= summary.success_hi).all()
    assert (summary.return_lo <= summary["return"]).all() and (summary["return"] <= summary.return_hi).all()
    assert "untrained" in capsys.readouterr().out
    assert main(["calibrate", "--backend", "no-such-engine"]) == 2


def test_wilson_intervals_and_held_out_staircase_seeds():
    from stairbench.benchmark.calibrate import TUNING_SEEDS, plan
    from stairbench.benchmark.stats import wilson

    lo, hi = wilson(15, 100)
    assert lo == pytest.approx(0.0930, abs=1e-3) and hi == pytest.approx(0.2321, abs=1e-3)
    assert wilson(0, 500) == (0.0, pytest.approx(0.00762, abs=1e-4))
    episodes = plan(500, 1000, DEFAULT_ROBOT, 4)
    generator = {e.seed for e in episodes if e.probe == "untrained" and e.stair_name == "generator"}
    tuning = {e.seed for e in episodes if e.stair_name == "tuning"}
    assert generator == set(range(1000, 1500)) and tuning == set(TUNING_SEEDS) and not generator & tuning
    with pytest.raises(ValueError, match="must not overlap the tuning seeds"):
        plan(500, 0, DEFAULT_ROBOT, 4)
