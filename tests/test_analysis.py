"""The reproduction pipeline end to end at a tiny scale: run, analyze, compare."""

import json
import shutil

import numpy as np
import pandas as pd
import pytest
from helpers import SMOKE_BACKENDS, rewrite_run_file, stairbench

from stairbench.analysis.claims import CLAIMS
from stairbench.analysis.curves import ema
from stairbench.benchmark.evaluation import COLUMNS as EVALUATION_COLUMNS


def test_smoke_writes_every_table_figure_and_the_report(smoke):
    _, report = smoke
    expected = [
        "REPORT.md",
        "claims.csv",
        "generalisation.csv",
        "tables/table1_staircases.md",
        "tables/table1_staircases.csv",
    ]
    for backend in SMOKE_BACKENDS:
        for t in ("table2_learning", "table3_testing"):
            expected += [f"tables/{t}_{backend}.md", f"tables/{t}_{backend}.csv"]
    expected += [
        "tables/transfer.csv",
        "tables/transfer.md",
        "figures/transfer.png",
        "figures/transfer.pdf",
        "tables/aggregates.csv",
        "tables/aggregates.md",
        "tables/improvement.csv",
        "figures/aggregates.png",
        "figures/claims.png",
        "figures/claims.pdf",
    ]
    for fig in (
        "fig5_return",
        "fig5_shaped_return",
        "fig6_instability",
        "fig6_instability_chassis",
        "fig7_projection",
        "fig8_return_noise",
        "fig5a_configurations",
    ):
        expected += [f"figures/{fig}.png", f"figures/{fig}.pdf"]
    for name in expected:
        assert (report / name).stat().st_size > 0, name


def test_without_figures_every_table_and_claim_is_the_same_and_no_image_is_linked(smoke, tmp_path):
    """``--no-figures`` draws nothing and leaves out the images, even those an earlier analysis left
    in its folder; every table, claim and line of REPORT.md besides is the full analysis'."""
    import re

    runs, report = smoke
    out = tmp_path / "report"
    shutil.copytree(report / "figures", out / "figures")  # an earlier analysis' images, now stale
    before = {p.name: p.stat().st_mtime_ns for p in (out / "figures").iterdir()}
    stairbench("analyze", str(runs), "--out", str(out), "--no-figures")
    assert {p.name: p.stat().st_mtime_ns for p in (out / "figures").iterdir()} == before
    for name in [
        "claims.csv",
        "generalisation.csv",
        *(p.relative_to(report).as_posix() for p in (report / "tables").iterdir()),
    ]:
        assert (out / name).read_bytes() == (report / name).read_bytes(), name
    text = (out / "REPORT.md").read_text()
    assert "![" not in text
    assert text == re.sub(r"!\[[^\]]*\]\(figures/[^)]+\)\n\n\*[^\n]*\*\n\n", "", (report / "REPORT.md").read_text())


def test_tables_hold_the_expected_rows(smoke):
    _, report = smoke
    t1 = pd.read_csv(report / "tables/table1_staircases.csv")
    assert list(t1["type"]) == ["small", "medium", "big"]
    assert t1["rise [m]"].is_monotonic_increasing
    for backend in SMOKE_BACKENDS:
        for table in ("table2_learning", "table3_testing"):
            t = pd.read_csv(report / f"tables/{table}_{backend}.csv")
            assert list(t.columns) == ["reading", "measure", "Without", "Low", "Medium", "High"]
            assert list(t.reading.unique()) == ["every episode", "converged"]
            assert set(t.measure) == {
                "I, centroid G [m]",
                "I, chassis origin [m]",
                "P/P_max, every step",
                "P/P_max, G over the incline",
            }
            every = t[(t.reading == "every episode") & (t.measure == "P/P_max, every step")]
            assert all(
                "±" in cell and "(n=" in cell for cell in every[["Without", "Low", "Medium", "High"]].values.ravel()
            )
            near = pd.read_csv(report / f"tables/{table}_{backend}_closeness.csv")
            assert set(near["paper measure"]) == {"I", "P/P_max"}
    text = (report / "REPORT.md").read_text()
    assert "nearest readings" in text and "nearness is not correctness" in text


def test_report_lists_every_claim_per_engine_with_intervals(smoke):
    _, report = smoke
    claims = pd.read_csv(report / "claims.csv")
    assert len(claims) == len(SMOKE_BACKENDS) * len(CLAIMS)
    assert set(claims.configuration) == {"ppo2"}  # one configuration analyses without --variant
    assert set(claims.verdict) <= {"holds", "contradicted", "inconclusive"}
    assert set(claims.runs) == {1}
    assert set(claims.backend) == set(SMOKE_BACKENDS)
    text = (report / "REPORT.md").read_text()
    for claim in CLAIMS:
        assert claim.text in text
    assert "Generalisation to unseen staircases" in text and "Headline" in text
    assert all(f"- {b}: " in text and "of seeds 0-0 reach 0.9 ->" in text for b in SMOKE_BACKENDS)


def test_generalisation_uses_held_out_staircases_only(smoke):
    from stairbench.core.spec import TABLE_I

    _, report = smoke
    g = pd.read_csv(report / "generalisation.csv")
    table_one = {(round(s.rise, 6), round(np.degrees(s.angle), 6)) for s in TABLE_I.values()}
    assert not {(round(r, 6), round(a, 6)) for r, a in zip(g.rise, g.angle_deg)} & table_one
    assert len(g) == 6 * len(SMOKE_BACKENDS) * 4  # every run, each on the 2 x 2 held-out grid in its own engine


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


def test_transfer_matrix_covers_every_pair_and_its_diagonal_is_the_generalisation(smoke):
    _, report = smoke
    t = pd.read_csv(report / "tables/transfer.csv")
    n = len(SMOKE_BACKENDS)
    assert len(t) == 6 * n * n * 2  # conditions x train x test x {Table I, held-out}
    g = pd.read_csv(report / "generalisation.csv")
    own = t[(t.train == t.test) & (t.set == "held-out")].set_index(["train", "condition"]).success
    general = g.assign(condition=g.reward + "-" + g.noise).groupby(["backend", "condition"]).success.mean()
    assert own.sort_index().values == pytest.approx(general.sort_index().values)
    assert "## Generalisation and sim-to-sim transfer" in (report / "REPORT.md").read_text()


def test_transfer_loss_pairs_each_run_with_itself():
    from stairbench.analysis.transfer import losses, per_run

    rows = []
    for seed, own_success in ((0, 1.0), (1, 0.0), (2, 1.0)):
        for test, success in (("a", own_success), ("b", own_success - 0.5 * own_success)):
            for metric, value in (("success", success), ("progress", success)):
                rows.append(("a", "default", "none", seed, test, "held-out", "h0", 0.3, 25.0, metric, value))
    ev = pd.DataFrame(
        rows,
        columns=EVALUATION_COLUMNS,
    )
    lost = losses(per_run(ev)).iloc[0]
    # per-run changes -0.5, 0, -0.5: an unpaired difference of means would be the same mean, but the
    # interval must come from the three paired changes only
    assert lost["success change"] == pytest.approx(-1 / 3)
    assert lost["success change_lo"] == pytest.approx(-0.5) and lost["success change_hi"] == pytest.approx(0.0)
    assert lost.runs == 3


def test_a_variant_tree_puts_its_verdicts_beside_the_main_trees(smoke, mujoco_copy, tmp_path):
    """``--variant NAME=DIR``: claims.csv and REPORT.md give every claim under both configurations,
    in a column that names them; the overlay figure is drawn; the learner table sets the variant's
    final policies, evaluated, beside the main tree's."""
    runs, _ = smoke
    mujoco = mujoco_copy
    out = tmp_path / "report"
    stairbench("analyze", str(mujoco), "--out", str(out), "--variant", f"again={mujoco}")
    claims = pd.read_csv(out / "claims.csv")
    assert set(claims.configuration) == {"ppo2", "again"}
    assert len(claims) == 2 * len(CLAIMS)
    text = (out / "REPORT.md").read_text()
    grid = text.split("## The verdicts", 1)[1].split("\n## ", 1)[0]
    assert "| mujoco ppo2 n=1 " in grid and "| mujoco again n=1 " in grid
    assert (out / "figures/fig5a_configurations.png").stat().st_size > 0
    table = pd.read_csv(out / "tables" / "learners_table.csv")
    again = table[table.configuration == "again"]
    assert set(table.configuration) == {"ppo2", "again"} and len(again)
    assert (again["held-out success, own engine"] != "–").all()
    bad = stairbench("analyze", str(runs), "--out", str(out), "--variant", str(runs), check=False)
    assert bad.returncode != 0 and "NAME=DIR" in bad.stderr + bad.stdout


def test_tolerance_mode_asks_the_new_mean_to_lie_in_the_baselines_range():
    from stairbench.analysis.compare import in_range

    baseline = [0.2, 0.9, 0.6]
    assert in_range([0.95, 1.0, 1.0], baseline, 0.1)  # mean 0.983, within 0.9 + 0.1
    assert not in_range([1.0, 1.0, 1.05], baseline, 0.1)  # mean 1.017
    assert not in_range([0.0, 0.1, 0.0], baseline, 0.1)  # mean 0.033, below 0.2 - 0.1
    assert in_range([0.6], [0.6], 0.0)
