import shutil
from pathlib import Path

import pytest
from helpers import ALL_BACKENDS, SMOKE_BACKENDS

import stairbench as _stairbench  # noqa: F401  (registers StairClimb-v1)

# The groups that took longest (`pytest --durations=0`, about 40-80 s each), handed out first.
LONGEST_FIRST = ("smoke", "test_runner.py", "test_learners.py", "test_plugins.py", "test_robots.py", "test_descent.py")


# Under pytest-xdist (`make test` runs two workers) each module's tests share a worker, so that its
# module fixtures are built once.  Each worker builds the smoke fixture for itself, so every module
# with a test that uses the smoke pipeline goes to one worker with the others: found from the
# fixtures the tests ask for, so that a new user of the smoke tree cannot build it twice by accident.
# xdist hands the groups out in the order they were collected, so the longest go first, and none of
# them can start last and run on alone while the other worker idles.
def pytest_collection_modifyitems(items):
    smoke_users = {item.path for item in items if "smoke" in getattr(item, "fixturenames", ())}
    groups = {}
    for item in items:
        groups[item] = "smoke" if item.path in smoke_users else item.path.name
        item.add_marker(pytest.mark.xdist_group(groups[item]))
    rank = {group: i for i, group in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(groups[item], len(rank)))


@pytest.fixture(params=ALL_BACKENDS)
def backend_name(request):
    """Every registered backend: a new backend inherits the whole env and physics suite."""
    return request.param


@pytest.fixture(scope="session")
def smoke(tmp_path_factory):
    """A tree of `make smoke`'s shape, written without physics (tests/synthetic.py): the paper's six
    conditions in MuJoCo and PyBullet, one seed, each policy evaluated on Table I and a 2 x 2
    held-out grid in both; analysed by the CLI.  The real pipeline's tree is `with_descent`'s."""
    from helpers import stairbench
    from synthetic import build_tree

    root = tmp_path_factory.mktemp("smoke")
    runs, report = build_tree(root / "runs", SMOKE_BACKENDS), root / "report"
    out = stairbench("analyze", str(runs), "--out", str(report))
    assert str(report / "REPORT.md") in out.stdout.replace("\n", "")
    return runs, report


@pytest.fixture(scope="session")
def with_sac(smoke, tmp_path_factory):
    """MuJoCo's six PPO runs of the smoke tree and SAC's three rewards beside them (synthetic,
    evaluated in MuJoCo), analysed: a tree of two learners."""
    from helpers import stairbench
    from synthetic import build_tree

    root = tmp_path_factory.mktemp("learners")
    runs, report = root / "runs", root / "report"
    shutil.copytree(smoke[0] / "mujoco", runs / "mujoco")
    build_tree(runs, ["mujoco"], ["default", "nesm", "sp"], learner="sac")
    stairbench("analyze", str(runs), "--out", str(report))
    return runs, report


@pytest.fixture
def mujoco_copy(smoke, tmp_path):
    """A copy of MuJoCo's six runs of the smoke tree, for the tests that analyze a whole tree: half
    of the analysis to draw, and nothing they check depends on the other engine's runs."""
    runs, _ = smoke
    out = tmp_path / "mujoco-runs"
    shutil.copytree(runs / "mujoco", out / "mujoco")
    return out


@pytest.fixture(scope="session")
def with_descent(tmp_path_factory):
    """The paper's six ascent conditions in MuJoCo (one seed) and descent's eight beside them (two
    seeds, each evaluated on Table I and the 4 x 4 held-out grid of the stored calibration),
    synthetic and evaluated in MuJoCo, analysed without figures with MuJoCo's stored descent
    calibration (real, committed under results/calibration); and the ascent runs analysed alone,
    for comparison.  A
    real descent run is test_descent.py's, a real calibration test_calibration.py's."""
    from helpers import stairbench
    from synthetic import build_tree

    root = tmp_path_factory.mktemp("descent")
    runs, report, alone = root / "runs", root / "report", root / "ascent-alone"
    build_tree(root / "ascent-runs", ["mujoco"])
    shutil.copytree(root / "ascent-runs", runs)
    build_tree(runs, ["mujoco"], task="descent", seeds=2, grid_side=4)
    (report / "calibration").mkdir(parents=True)
    for stored in (Path(__file__).parents[1] / "results" / "calibration").glob("mujoco-descent*.csv"):
        shutil.copy(stored, report / "calibration" / stored.name)
    # tables, claims and reports only: descent's figures are drawn by test_report.py's descent-alone tree
    stairbench("analyze", str(runs), "--out", str(report), "--calibration", str(report / "calibration"), "--no-figures")
    stairbench("analyze", str(root / "ascent-runs"), "--out", str(alone), "--no-figures")
    return runs, report, alone
