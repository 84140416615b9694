"""Plugins: rewards, noise levels and backends from code outside the package.

Two routes, both loading code the user chose to run, never code named by a results tree:

* **Entry points** of installed distributions, in the groups ``stairbench.rewards``,
  ``stairbench.noise`` and ``stairbench.backends``; each names a module (or ``module:attr``)
  whose import registers what it defines.  A group is loaded when its registry's package is first
  imported (``rewards``, ``benchmark.noise``, ``backends``), so the driver, spawned pool workers
  and Ray workers all see the same registries.
* ``--plugin MODULE`` for code that is not installed: an importable module name or a ``.py``
  file.  ``stairbench run`` passes the list to every worker in the config and records it beside
  the sweep (``benchmark.runner.record_plugins``), so that a resumed sweep loads the same plugins.

A plugin that fails to load raises :class:`PluginError`, naming the plugin, its distribution and
what failed.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from importlib import metadata
from pathlib import Path

GROUPS = ("stairbench.rewards", "stairbench.noise", "stairbench.backends")
_loaded: dict[str, str] = {}  # plugin spec -> module name


class PluginError(ValueError):
    """A plugin that could not be loaded."""


def load_entry_points(group: str) -> None:
    """Import every module that an installed distribution declares in ``group``."""
    for ep in metadata.entry_points(group=group):
        key = f"{group}:{ep.name}"
        if key in _loaded:
            continue
        _loaded[key] = ep.value
        dist = f"{ep.dist.name} {ep.dist.version}" if ep.dist else "an unknown distribution"
        try:
            ep.load()
        except Exception as err:
            raise PluginError(f"plugin {ep.name!r} ({ep.value}) of {dist}, entry point group {group}, failed to "
                              f"load: {type(err).__name__}: {err}") from err


def load_plugin(spec: str) -> str:
    """Import one ``--plugin``: a module name, or a path to a ``.py`` file; returns its module name."""
    if spec in _loaded:
        return _loaded[spec]
    try:
        if spec.endswith(".py") or "/" in spec:
            path = Path(spec)
            if not path.is_file():
                raise FileNotFoundError(f"no such file {path}")
            name = path.stem
            module_spec = importlib.util.spec_from_file_location(name, path)
            module = importlib.util.module_from_spec(module_spec)
            sys.modules[name] = module
            module_spec.loader.exec_module(module)
        else:
            name = importlib.import_module(spec).__name__
    except Exception as err:
        sys.modules.pop(Path(spec).stem if spec.endswith(".py") else spec, None)
        raise PluginError(f"plugin {spec!r} failed to load: {type(err).__name__}: {err}") from err
    _loaded[spec] = name
    return name


def resolved(specs: list[str]) -> list[str]:
    """The plugin specs as workers and later commands can load them: files as absolute paths."""
    return [str(Path(s).resolve()) if s.endswith(".py") or "/" in s else s for s in specs]


def load_plugins(specs: list[str] | None) -> None:
    """Load every installed entry point and each of ``specs``."""
    for group in GROUPS:
        load_entry_points(group)
    for spec in specs or []:
        load_plugin(spec)


def files_inside(root: Path, specs: list[str]) -> list[str]:
    """The plugin files among ``specs`` that lie inside ``root``."""
    root = Path(root).resolve()
    return [s for s in specs if (s.endswith(".py") or "/" in s) and root in Path(s).resolve().parents]
