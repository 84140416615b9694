"""mypy over the package under its installed names (``make typecheck``; ``make test`` runs it).

pyproject's ``package-dir`` installs ``backends/`` as ``stairbench.backends`` and so on, through
setuptools' editable finder, an import hook that no type checker runs.  mypy names a module from
its path under ``mypy_path``, so a tree of links laid out as installed (``.venv/typecheck/``) gives
it the installed names; pyright does not follow linked folders.  Findings are printed with the
repository's own paths.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TREE = ROOT / ".venv" / "typecheck"


def package_dirs() -> dict[str, str]:
    """Top-level part -> its folder, as pyproject maps them."""
    mapping = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-dir"]
    return {name: folder for name, folder in mapping.items() if name.count(".") <= 1}


def link_tree() -> dict[str, str]:
    """Lay the parts out as installed under TREE; return each linked prefix -> the repository's."""
    shutil.rmtree(TREE, ignore_errors=True)
    prefixes = {}
    for name, folder in package_dirs().items():
        target = TREE / name.replace(".", "/")
        if "." not in name:  # the face: its files, beside which the parts are linked
            target.mkdir(parents=True)
            for source in (ROOT / folder).glob("*.py"):
                (target / source.name).symlink_to(source)
        else:
            target.symlink_to(ROOT / folder, target_is_directory=True)
        prefixes[f"{name.replace('.', '/')}/"] = f"{folder}/"
    return prefixes


def repository_path(line: str, prefixes: dict[str, str]) -> str:
    for linked in sorted(prefixes, key=len, reverse=True):
        if line.startswith(linked):
            return prefixes[linked] + line[len(linked) :]
    return line


def main() -> int:
    prefixes = link_tree()
    command = [sys.executable, "-m", "mypy", "--config-file", str(ROOT / "pyproject.toml"),
               "--cache-dir", str(ROOT / ".venv" / "mypy_cache"), "-p", "stairbench"]  # fmt: skip
    env = {**os.environ, "MYPYPATH": str(TREE)}
    out = subprocess.run(command, cwd=TREE, env=env, capture_output=True, text=True)
    for line in (out.stdout + out.stderr).splitlines():
        print(repository_path(line, prefixes))
    return out.returncode


if __name__ == "__main__":
    sys.exit(main())
