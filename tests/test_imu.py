"""The IMU every engine is read through (``backends.base.MotionTrace``): one sample rate and filter."""

import math

import pytest

from stairbench.backends import make_backend
from stairbench.backends.base import IMU_PERIOD, MotionTrace
from stairbench.core.spec import DEFAULT_ROBOT, StairSpec

CONTROL_PERIOD = 0.3


def feed(trace: MotionTrace, timestep: float, rate_at) -> list[float]:
    """One control period of engine steps whose pitch rate is ``rate_at(t)`` at each step's end, and
    the period's Motion as the IMU reads it."""
    trace.begin()
    steps = round(CONTROL_PERIOD / timestep)
    for k in range(1, steps + 1):
        trace.add(rate_at(k * timestep), 0.0)
    return trace.motion()


@pytest.mark.parametrize("timestep", [0.012, 0.02, 0.002])
def test_a_turn_then_a_stop_reads_the_same_in_every_step_size(timestep):
    """2 rad/s for 0.12 s, then still: every engine step size gives 15 samples per period whose mean
    |rate| is the angle turned over the period (0.24 rad / 0.3 s), the peak 2 rad/s, the last 0."""
    trace = MotionTrace(timestep)
    motion = feed(trace, timestep, lambda t: 2.0 if t <= 0.12 + 1e-9 else 0.0)
    assert motion.peak_pitch_rate == pytest.approx(2.0)
    assert motion.mean_pitch_rate == pytest.approx(0.8)
    assert motion.pitch_rate == 0.0
    assert trace._n == round(CONTROL_PERIOD / IMU_PERIOD)


def test_a_shock_shorter_than_a_sample_is_spread_over_its_sample():
    """A 12 ms spike of 5 rad/s inside one 20 ms sample reads 5 * 12 / 20 = 3 rad/s: the box filter
    every engine shares, whatever its own step."""
    trace = MotionTrace(0.012)
    motion = feed(trace, 0.012, lambda t: 5.0 if abs(t - 0.036) < 1e-9 else 0.0)
    # the spike's step, (24, 36] ms, lies 16 ms in the sample (20, 40] and 4 ms in none other
    assert motion.peak_pitch_rate == pytest.approx(5.0 * 0.012 / IMU_PERIOD)


def test_a_free_fall_accelerates_at_g():
    trace = MotionTrace(0.02)
    trace.restart()
    trace.begin()
    for k in range(1, 16):
        trace.add(0.0, -9.81 * 0.02 * k)
    assert trace.motion().peak_vertical_accel == pytest.approx(9.81)


@pytest.mark.parametrize("pitch_rate", [2.0, -1.5])
def test_every_engine_reads_a_known_turn_the_same(pitch_rate):
    """The robot thrown up clear of the ground, its chassis turning at a set rate: in free flight
    each engine's IMU reads that rate as the period's peak and g as its vertical acceleration, within
    1 %, and the chassis has turned that way."""
    peaks, accels = {}, {}
    for name in ("mujoco", "pybullet", "dart"):
        backend = make_backend(name, DEFAULT_ROBOT, CONTROL_PERIOD)
        backend.build(StairSpec(rise=0.2, angle=0.4))
        backend.reset(-5.0, (0.0, 0.0))
        backend.set_track_drive(False)
        backend.launch(1.5, pitch_rate)
        before = backend.chassis_pose()
        backend.step()
        after = backend.chassis_pose()
        motion = backend.motion()
        backend.close()
        turned = math.atan2(after.rot[2, 0], after.rot[0, 0]) - math.atan2(before.rot[2, 0], before.rot[0, 0])
        assert math.copysign(1, turned) == math.copysign(1, pitch_rate) and abs(turned) > 0.9 * abs(pitch_rate) * 0.25
        peaks[name], accels[name] = motion.peak_pitch_rate, motion.peak_vertical_accel
    for name in peaks:
        assert peaks[name] == pytest.approx(abs(pitch_rate), rel=0.01), name
        assert accels[name] == pytest.approx(9.81, rel=0.01), name
