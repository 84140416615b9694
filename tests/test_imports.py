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


def module_name(package: str, folder: Path, path: Path) -> str:
    parts = list(path.relative_to(folder).with_suffix("").parts)
    return ".".join([package, *(parts[:-1] if parts[-1] == "__init__" else parts)])


def modules(root: Path = ROOT, folders: dict[str, str] = SOURCE_FOLDERS) -> dict[str, Path]:
    found = {}
    for package, folder in folders.items():
        for path in (root / folder).rglob("*.py"):
            name = module_name(package, root / folder, path)
            if name.count(".") == package.count(".") or name.startswith(package + "."):
                found.setdefault(name, path)
    return found


def imported_modules(path: Path, known: set[str]) -> set[str]:
    """The known modules that ``path`` imports anywhere in its source, lazy imports included.
    ``from stairbench import backends`` imports the module ``stairbench.backends``, not the face."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            submodules = {f"{node.module}.{a.name}" for a in node.names} & known
            names |= submodules or {node.module}
    return names & known


def imported_names(path: Path) -> set[str]:
    """Every dotted name an import statement of ``path`` names (modules and the names taken from them)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names |= {node.module} | {f"{node.module}.{a.name}" for a in node.names}
    return names


def import_graph(root: Path = ROOT, folders: dict[str, str] = SOURCE_FOLDERS) -> dict[str, set[str]]:
    """Module -> the package modules it imports."""
    mods = modules(root, folders)
    return {name: imported_modules(path, set(mods)) - {name} for name, path in mods.items()}


def part_of(module: str, parts: list[str]) -> str:
    """The part (a top-level package folder) a module lies in: the longest package name it starts with."""
    return max((p for p in parts if module == p or module.startswith(p + ".")), key=len)


def package_graph(graph: dict[str, set[str]], parts: list[str]) -> dict[str, set[str]]:
    """Part -> the other parts its modules import: a circle here is a circle between packages, even
    when no module imports itself back."""
    out: dict[str, set[str]] = {p: set() for p in parts}
    for module, targets in graph.items():
        out[part_of(module, parts)] |= {part_of(t, parts) for t in targets} - {part_of(module, parts)}
    return out


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every circle found by a depth-first search (each reported once per entry point)."""
    found, state = [], {}

    def visit(node, path):
        state[node] = "open"
        for nxt in sorted(graph[node]):
            if state.get(nxt) == "open":
                found.append([*path[path.index(nxt) :], nxt])
            elif nxt not in state:
                visit(nxt, [*path, nxt])
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    return found


def test_the_cycle_finder_finds_a_circle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == [["a", "b", "c", "a"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def write_tree(root: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)


def test_a_circle_between_packages_is_found_where_no_module_circles(tmp_path):
    # two parts whose modules import each other's *other* modules: no module imports itself back
    write_tree(
        tmp_path,
        {
            "a/__init__.py": "",
            "a/x.py": "from pkg.b import y\n",
            "a/w.py": "",
            "b/__init__.py": "",
            "b/y.py": "",
            "b/z.py": "import pkg.a.w\n",
        },
    )
    folders = {"pkg.a": "a", "pkg.b": "b"}
    graph = import_graph(tmp_path, folders)
    assert graph["pkg.a.x"] == {"pkg.b.y"} and graph["pkg.b.z"] == {"pkg.a.w"}
    assert cycles(graph) == []
    assert cycles(package_graph(graph, list(folders))) == [["pkg.a", "pkg.b", "pkg.a"]]


def test_no_package_imports_another_that_imports_it_back():
    parts = list(SOURCE_FOLDERS)
    assert "stairbench.core" in parts
    packages = package_graph(import_graph(), parts)
    assert cycles(packages) == [], packages
    # the foundation stands on nothing of the package, and the engines and rewards on it alone
    assert packages["stairbench.core"] == set()
    assert packages["stairbench.backends"] == packages["stairbench.rewards"] == {"stairbench.core"}


def test_no_module_of_the_package_imports_itself_through_others():
    graph = import_graph()
    assert "stairbench.benchmark.store" in graph and "stairbench.benchmark.runner" in graph["stairbench.cli"]
    # a package's __init__ importing its own submodules (the registries) is not a circle of modules
    acyclic = {m: {t for t in ts if not m.startswith(t + ".")} for m, ts in graph.items()}
    assert cycles(acyclic) == []


def test_the_parts_stand_below_the_face_and_the_task_below_the_analysis():
    graph = import_graph()
    below_analysis = [
        m for m in graph if m.startswith(("stairbench.benchmark", "stairbench.backends", "stairbench.rewards"))
    ]
    assert len(below_analysis) > 20
    assert {
        m: sorted(t for t in graph[m] if t.startswith("stairbench.analysis"))
        for m in below_analysis
        if any(t.startswith("stairbench.analysis") for t in graph[m])
    } == {}
    parts = [m for m in graph if not m.startswith(("stairbench.cli", "stairbench.__main__"))]
    assert [m for m in parts if "stairbench.cli" in graph[m]] == []


def test_no_source_file_imports_the_old_top_level_names():
    """Inside the repository `import backends` would still resolve (the working directory is on
    sys.path), and load a second copy of every registry; installed, it fails."""
    sources = [p for folder in [*SOURCE_FOLDERS.values(), "tests", "examples"] for p in (ROOT / folder).rglob("*.py")]
    found = {
        str(p.relative_to(ROOT)): sorted(n for n in imported_names(p) if n.split(".")[0] in OLD_NAMES) for p in sources
    }
    assert {k: v for k, v in found.items() if v} == {}


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The distribution's wheel, built from a copy of what it is built from (setuptools builds in
    the source tree, and the repository should not keep its build/)."""
    source, out = tmp_path_factory.mktemp("source"), tmp_path_factory.mktemp("wheel")
    for name in ["pyproject.toml", "README.md", *SOURCE_FOLDERS.values()]:
        copy = shutil.copytree if (ROOT / name).is_dir() else shutil.copy
        copy(ROOT / name, source / name)
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "--wheel-dir", str(out), str(source)],
        check=True,
        capture_output=True,
        timeout=300,
    )
    return next(out.glob("stairbench-*.whl"))


def test_the_built_wheel_installs_one_top_level_name_and_every_module(wheel):
    with zipfile.ZipFile(wheel) as zf:
        names = zf.namelist()
    dist_info = {n.split("/")[0] for n in names if n.split("/")[0].endswith(".dist-info")}
    assert {n.split("/")[0] for n in names} - dist_info == {"stairbench"}
    assert {
        f"stairbench/{'/'.join(m.split('.')[1:])}"
        for m in ("stairbench.backends.mujoco.backend", "stairbench.benchmark.env", "stairbench.cli")
    } <= {n.removesuffix(".py") for n in names}
    assert "stairbench/benchmark/configs/ppo2.yaml" in names
    with zipfile.ZipFile(wheel) as zf:
        top_level = zf.read(f"{dist_info.pop()}/top_level.txt").decode().split()
    assert top_level == ["stairbench"]


def test_a_users_own_benchmark_and_analysis_modules_change_nothing(tmp_path):
    for name in OLD_NAMES:
        (tmp_path / f"{name}.py").write_text("raise RuntimeError('the user script was imported')\n")
    script = (
        "import gymnasium as gym, stairbench\n"
        "from stairbench.analysis import pipeline as report\n"
        "env = gym.make('StairClimb-v1', backend='mujoco')\n"
        "obs, info = env.reset(seed=0)\n"
        "print(report.__name__, obs.shape)\n"
    )
    out = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["stairbench.analysis.pipeline", "(4,)"]
