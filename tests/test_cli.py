import subprocess
import sys

import pytest

from stairbench.cli import main


def test_play_climbs_the_big_staircase_and_reports_the_outcome(capsys):
    assert main(["play", "--backend", "mujoco", "--stair", "big"]) == 0
    out = capsys.readouterr().out
    assert "outcome: success" in out and "P/P_max" in out


def test_python_dash_m_benchmark_runs_and_is_quiet():
    out = subprocess.run(
        [sys.executable, "-m", "stairbench", "play", "--backend", "pybullet", "--stair", "small"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert "pybullet build time" not in out.stdout + out.stderr
    assert "outcome: success" in out.stdout


def test_help_speaks_to_a_user_with_the_order_of_the_verbs_and_an_example(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--help"])
    text = capsys.readouterr().out
    assert done.value.code == 0
    order = [text.index(f"\n  {verb} ") for verb in ("play", "calibrate", "list", "run", "analyze", "compare")]
    assert order == sorted(order)
    assert "stairbench run --backend mujoco" in text and "face of the package" not in text
