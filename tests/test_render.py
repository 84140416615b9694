"""`stairbench render` replays a stored baseline policy, read as tensors, and films it climbing."""

from pathlib import Path

import numpy as np
import pytest
from helpers import stairbench

BASELINES = Path(__file__).parents[1] / "results" / "baselines"

# A Table I staircase that each engine's stored default/none seed 0 policy climbs, in its stored
# evaluation and when replayed on another CPU: big in MuJoCo, as README shows, and the short small
# one elsewhere (a render costs a few seconds per engine).  A replay need not be bit-identical
# across CPUs (MKL's kernels differ in the last bits, and the closed loop amplifies them: MuJoCo's
# policy climbs big in 47 steps in the stored evaluation, in 44 on another host), so the test asks
# for the climb, not the step count.
CLIMBS = {"mujoco": "big", "pybullet": "small", "dart": "small"}


@pytest.mark.parametrize("backend", sorted(CLIMBS))
def test_render_films_a_stored_policy_climbing(tmp_path, backend):
    import imageio.v2 as imageio

    gif = tmp_path / f"{backend}.gif"
    run = BASELINES / backend / "default-none" / "seed0"
    out = stairbench("render", str(run), "--stair", CLIMBS[backend], "--out", str(gif))
    text = " ".join(out.stdout.split())
    assert "success True" in text and f"frames: all in {gif.resolve()}" in text
    frames = imageio.mimread(gif)
    assert len(frames) > 10
    assert frames[0].shape[:2] == (480, 640)
    assert np.std(frames[0]) > 5 and not np.array_equal(frames[0], frames[-1])


def hull_pixels(frame: np.ndarray) -> np.ndarray:
    """Where the hull's blue (look.RGBA["chassis"]) shows."""
    rgb = frame[..., :3].astype(int)
    return (rgb[..., 2] > rgb[..., 0] + 60) & (rgb[..., 2] > rgb[..., 1] + 20)


def hull_columns(frame: np.ndarray) -> int:
    """The hull's width in pixels: the span of the columns where it shows."""
    columns = np.where(hull_pixels(frame).any(axis=0))[0]
    return int(columns.max() - columns.min())


@pytest.mark.parametrize("robot", ["default", "jaguar", "absolem"])
def test_every_engine_films_each_robot_from_the_same_camera(robot):
    """Each robot at the start of its big staircase, in every engine: the hull spans the pixels that
    the shared camera (3 m away, 45 degree field of view, 640 x 480) gives its length; the
    perspective engines may see its near face up to D / (D - half its width) larger, DART draws
    the side view without perspective."""
    import math

    from stairbench.backends import look
    from stairbench.backends.geometry import chassis
    from stairbench.benchmark.env import TraversalEnv
    from stairbench.core.robots import get_robot
    from stairbench.core.spec import table_one

    spec = get_robot(robot)
    half_length, half_width, _ = chassis(spec).half_extents
    frame_width = 2 * look.CAMERA_DISTANCE * math.tan(math.radians(look.CAMERA_FOV / 2)) * 640 / 480
    flat = 2 * half_length / frame_width * 640
    nearest = flat * look.CAMERA_DISTANCE / (look.CAMERA_DISTANCE - half_width)
    for backend in ("mujoco", "pybullet", "dart"):
        env = TraversalEnv(backend=backend, robot=robot, render_mode="rgb_array")
        env.reset(seed=0, options={"stair": table_one(spec)["big"]})
        frame = env.render()
        env.close()
        assert frame.shape[:2] == (480, 640)
        assert 0.97 * flat <= hull_columns(frame) <= 1.03 * nearest, backend


def test_play_films_the_scripted_climb_as_a_gif_or_its_middle_frame(tmp_path):
    """`play --film`: every step as a GIF, or the middle frame as a PNG, the robot on the stairs
    (the hull higher in the frame than at the foot of the staircase)."""
    import imageio.v2 as imageio

    gif, png = tmp_path / "climb.gif", tmp_path / "climb.png"
    for path in (gif, png):
        out = stairbench("play", "--robot", "jaguar", "--stair", "small", "--film", str(path))
        assert "outcome: success" in " ".join(out.stdout.split())
    frames = imageio.mimread(gif)
    middle = frames[len(frames) // 2][..., :3].astype(int)  # a GIF's palette moves colours a little
    assert np.abs(imageio.imread(png)[..., :3].astype(int) - middle).mean() < 2

    def hull_top(frame: np.ndarray) -> int:
        return int(np.argmax(hull_pixels(frame).any(axis=1)))

    assert hull_top(frames[len(frames) // 2]) < hull_top(frames[0])
    refused = stairbench("play", "--film", str(tmp_path / "climb.mp4"), check=False)
    assert refused.returncode != 0 and "--film writes .gif or .png, not" in refused.stderr


def test_render_refuses_a_film_it_cannot_write_before_replaying(tmp_path):
    run = BASELINES / "mujoco" / "default-none" / "seed0"
    refused = stairbench("render", str(run), "--out", str(tmp_path / "climb.mp4"), check=False)
    assert refused.returncode != 0 and "--out writes .gif or .png, not" in refused.stderr
    assert not (tmp_path / "climb.mp4").exists()
