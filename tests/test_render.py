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
    assert "success True" in text and "GIF written" in text
    frames = imageio.mimread(gif)
    assert len(frames) > 10
    assert frames[0].shape[:2] == (480, 640)
    assert np.std(frames[0]) > 5 and not np.array_equal(frames[0], frames[-1])
