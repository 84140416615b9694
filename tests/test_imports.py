"""The package's import structure: one name, no circle, the face above its parts.

Modules are named as installed (``stairbench.backends.base`` for ``backends/base.py``), from the
folders that pyproject's package-dir maps under ``stairbench``.
"""

import ast
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from helpers import SOURCE_FOLDERS

ROOT = Path(__file__).parents[1]
OLD_NAMES = ("benchmark", "backends", "rewards", "analysis")


def module_name(package: str, folder: str, path: Path) -> str:
    parts = list(path.relative_to(ROOT / folder).with_suffix("").parts)
    return ".".join([package, *(parts[:-1] if parts[-1] == "__init__" else parts)])


def modules() -> dict[str, Path]:
    found = {}
    for package, folder in SOURCE_FOLDERS.items():
        for path in (ROOT / folder).rglob("*.py"):
            name = module_name(package, folder, path)
            if name.count(".") == package.count(".") or name.startswith(package + "."):
                found.setdefault(name, path)
    return found


def imported_names(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names |= {node.module} | {f"{node.module}.{a.name}" for a in node.names}
    return names


def import_graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports anywhere in its source, lazy imports included."""
    mods = modules()
    return {name: {t for t in imported_names(path) if t in mods and t != name} for name, path in mods.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every circle found by a depth-first search (each reported once per entry point)."""
    found, state = [], {}

    def visit(node, path):
        state[node] = "open"
        for nxt in sorted(graph[node]):
            if state.get(nxt) == "open":
                found.append(path[path.index(nxt):] + [nxt])
            elif nxt not in state:
                visit(nxt, path + [nxt])
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    return found


def test_the_cycle_finder_finds_a_circle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == [["a", "b", "c", "a"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_module_of_the_package_imports_itself_through_others():
    graph = import_graph()
    assert "stairbench.benchmark.store" in graph and "stairbench.benchmark.runner" in graph["stairbench.cli"]
    # a package's __init__ importing its own submodules (the registries) is not a circle of modules
    acyclic = {m: {t for t in ts if not m.startswith(t + ".")} for m, ts in graph.items()}
    assert cycles(acyclic) == []


def test_the_parts_stand_below_the_face_and_the_task_below_the_analysis():
    graph = import_graph()
    below_analysis = [m for m in graph if m.startswith(("stairbench.benchmark", "stairbench.backends", "stairbench.rewards"))]
    assert len(below_analysis) > 20
    assert {m: sorted(t for t in graph[m] if t.startswith("stairbench.analysis")) for m in below_analysis
            if any(t.startswith("stairbench.analysis") for t in graph[m])} == {}
    parts = [m for m in graph if not m.startswith(("stairbench.cli", "stairbench.__main__"))]
    assert [m for m in parts if "stairbench.cli" in graph[m]] == []


def test_no_source_file_imports_the_old_top_level_names():
    """Inside the repository `import backends` would still resolve (the working directory is on
    sys.path), and load a second copy of every registry; installed, it fails."""
    sources = [p for folder in [*SOURCE_FOLDERS.values(), "tests", "examples"] for p in (ROOT / folder).rglob("*.py")]
    found = {str(p.relative_to(ROOT)): sorted(n for n in imported_names(p) if n.split(".")[0] in OLD_NAMES)
             for p in sources}
    assert {k: v for k, v in found.items() if v} == {}


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The distribution's wheel, built from a copy of what it is built from (setuptools builds in
    the source tree, and the repository should not keep its build/)."""
    source, out = tmp_path_factory.mktemp("source"), tmp_path_factory.mktemp("wheel")
    for name in ["pyproject.toml", "README.md", *SOURCE_FOLDERS.values()]:
        copy = shutil.copytree if (ROOT / name).is_dir() else shutil.copy
        copy(ROOT / name, source / name)
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet",
                    "--wheel-dir", str(out), str(source)], check=True, capture_output=True, timeout=300)
    return next(out.glob("stairbench-*.whl"))


def test_the_built_wheel_installs_one_top_level_name_and_every_module(wheel):
    with zipfile.ZipFile(wheel) as zf:
        names = zf.namelist()
    dist_info = {n.split("/")[0] for n in names if n.split("/")[0].endswith(".dist-info")}
    assert {n.split("/")[0] for n in names} - dist_info == {"stairbench"}
    assert {f"stairbench/{'/'.join(m.split('.')[1:])}" for m in ("stairbench.backends.mujoco.backend",
                                                              "stairbench.benchmark.env", "stairbench.cli")} \
        <= {n.removesuffix(".py") for n in names}
    assert "stairbench/benchmark/configs/ppo2.yaml" in names
    with zipfile.ZipFile(wheel) as zf:
        top_level = zf.read(f"{dist_info.pop()}/top_level.txt").decode().split()
    assert top_level == ["stairbench"]


def test_a_users_own_benchmark_and_analysis_modules_change_nothing(tmp_path):
    for name in OLD_NAMES:
        (tmp_path / f"{name}.py").write_text("raise RuntimeError('the user script was imported')\n")
    script = ("import gymnasium as gym, stairbench\n"
              "from stairbench.analysis import report\n"
              "env = gym.make('StairClimb-v1', backend='mujoco')\n"
              "obs, info = env.reset(seed=0)\n"
              "print(report.__name__, obs.shape)\n")
    out = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["stairbench.analysis.report", "(4,)"]
