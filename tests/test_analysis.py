"""The reproduction pipeline end to end at a tiny scale: run, analyze, compare."""

import json
import shutil

import numpy as np
import pandas as pd
import pytest

from analysis.claims import CLAIMS
from analysis.curves import ema
from helpers import rewrite_run_file, stairbench


def test_smoke_writes_every_table_figure_and_the_report(smoke):
    _, report = smoke
    expected = ["REPORT.md", "claims.csv", "generalisation.csv", "tables/table1_staircases.md",
                "tables/table1_staircases.csv"]
    for backend in ("mujoco", "pybullet"):
        for t in ("table2_learning", "table3_testing"):
            expected += [f"tables/{t}_{backend}.md", f"tables/{t}_{backend}.csv"]
    for fig in ("fig5_return", "fig5_progress", "fig6_instability", "fig7_projection", "fig8_return_noise"):
        expected += [f"figures/{fig}.png", f"figures/{fig}.pdf"]
    for name in expected:
        assert (report / name).stat().st_size > 0, name


def test_tables_hold_the_expected_rows(smoke):
    _, report = smoke
    t1 = pd.read_csv(report / "tables/table1_staircases.csv")
    assert list(t1["type"]) == ["small", "medium", "big"]
    assert t1["rise [m]"].is_monotonic_increasing
    for backend in ("mujoco", "pybullet"):
        t2 = pd.read_csv(report / f"tables/table2_learning_{backend}.csv", index_col=0)
        assert list(t2.index) == ["I", "P/P_max"]
        assert list(t2.columns) == ["Without", "Low", "Medium", "High"]
        assert all("±" in cell for cell in t2.values.ravel())


def test_report_lists_every_claim_per_engine_with_intervals(smoke):
    _, report = smoke
    claims = pd.read_csv(report / "claims.csv")
    assert len(claims) == 2 * len(CLAIMS)
    assert set(claims.backend) == {"mujoco", "pybullet"}
    text = (report / "REPORT.md").read_text()
    for claim in CLAIMS:
        assert claim.text in text
    assert "Generalisation to unseen staircases" in text and "Headline" in text


def test_generalisation_uses_held_out_staircases_only(smoke):
    from benchmark.spec import TABLE_I

    _, report = smoke
    g = pd.read_csv(report / "generalisation.csv")
    table_one = {(round(s.rise, 6), round(np.degrees(s.angle), 6)) for s in TABLE_I.values()}
    assert not {(round(r, 6), round(a, 6)) for r, a in zip(g.rise, g.angle_deg)} & table_one
    assert len(g) == 12 * 4  # 12 runs, each on the 2 x 2 held-out grid in its own engine


def test_compare_passes_against_itself_and_fails_on_altered_values(smoke, tmp_path):
    runs, _ = smoke
    assert stairbench("compare", str(runs), "--baseline", str(runs)).returncode == 0
    altered = tmp_path / "altered"
    shutil.copytree(runs, altered)
    csv = altered / "mujoco/default-none/seed0/metrics.csv"
    df = pd.read_csv(csv)
    df.loc[(df.phase == "test") & (df.metric == "return"), "value"] += 0.5
    rewrite_run_file(csv, df.to_csv(index=False))
    out = stairbench("compare", str(altered), "--baseline", str(runs), check=False)
    assert out.returncode == 1
    assert "exact" in out.stdout and "OUT" in out.stdout


def test_compare_uses_tolerances_across_platforms(smoke, tmp_path):
    runs, _ = smoke
    other = tmp_path / "other"
    shutil.copytree(runs, other)
    for m in other.rglob("manifest.json"):
        manifest = json.loads(m.read_text())
        manifest["versions"]["torch"] = "0.0-elsewhere"
        m.write_text(json.dumps(manifest))
    out = stairbench("compare", str(other), "--baseline", str(runs))
    assert "tolerance" in out.stdout
    csv = other / "pybullet/sp-none/seed0/metrics.csv"
    df = pd.read_csv(csv)
    df.loc[df.metric == "projection", "value"] -= 0.2
    rewrite_run_file(csv, df.to_csv(index=False))
    assert stairbench("compare", str(other), "--baseline", str(runs), check=False).returncode == 1


def test_ema_matches_the_recurrence():
    x = np.array([0.0, 1.0, 1.0, 0.0])
    expected, acc = [], 0.0
    for v in x:
        acc = 0.8 * acc + 0.2 * v
        expected.append(acc)
    assert ema(x, 0.8) == pytest.approx(expected)


@pytest.mark.parametrize("backend", ["mujoco", "pybullet"])
def test_render_writes_a_gif_of_the_policy_climbing(smoke, tmp_path, backend):
    import imageio.v2 as imageio

    runs, _ = smoke
    gif = tmp_path / f"{backend}.gif"
    out = stairbench("render", str(runs / backend / "default-none/seed0"), "--stair", "small", "--out", str(gif))
    assert "GIF written" in out.stdout
    frames = imageio.mimread(gif)
    assert len(frames) > 10
    assert frames[0].shape[:2] == (480, 640)
    assert np.std(frames[0]) > 5 and not np.array_equal(frames[0], frames[-1])
