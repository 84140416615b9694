import subprocess
import sys

from stairbench.cli import main


def test_play_climbs_the_big_staircase_and_reports_the_outcome(capsys):
    assert main(["play", "--backend", "mujoco", "--stair", "big"]) == 0
    out = capsys.readouterr().out
    assert "outcome: success" in out and "P/P_max" in out


def test_python_dash_m_benchmark_runs_and_is_quiet():
    out = subprocess.run([sys.executable, "-m", "stairbench", "play", "--backend", "pybullet", "--stair", "small"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "pybullet build time" not in out.stdout + out.stderr
    assert "outcome: success" in out.stdout
