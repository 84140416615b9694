"""Plugins: rewards, noise levels, backends and learners from code outside the package.

Two routes, both loading code the user chose to run, never code named by a results tree:

* **Entry points** of installed distributions (:mod:`stairbench.core.entry_points`), loaded with the
  registries themselves.
* ``--plugin MODULE`` for code that is not installed: an importable module name or a ``.py``
  file.  ``stairbench run`` passes the list to every worker in the config and records it beside
  the sweep (:func:`record`), as provenance, not as an instruction: a resume loads only the
  plugins on its own command line and the installed entry points, and stops, naming them, when
  the tree records plugins that are neither (:func:`not_given`).  Nothing under a tree, or named
  by it, is ever imported; a plugin file inside the results tree is refused outright.

A plugin that fails to load raises :class:`PluginError`, naming the plugin and what failed.
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import sys
from pathlib import Path

from stairbench.core.entry_points import GROUPS, LOADED, PluginError, load_entry_points

RECORD = "plugins.json"
MAX_RECORD_BYTES = 64 * 1024  # a record names a few plugins; a larger one is not read


def load_plugin(spec: str) -> str:
    """Import one ``--plugin``: a module name, or a path to a ``.py`` file; returns its module name."""
    if spec in LOADED:
        return LOADED[spec]
    try:
        if spec.endswith(".py") or "/" in spec:
            path = Path(spec)
            if not path.is_file():
                raise FileNotFoundError(f"no such file {path}")
            name = path.stem
            module_spec = importlib.util.spec_from_file_location(name, path)
            if module_spec is None or module_spec.loader is None:
                raise PluginError(f"plugin {spec!r}: {path} cannot be loaded as a Python module")
            module = importlib.util.module_from_spec(module_spec)
            sys.modules[name] = module
            module_spec.loader.exec_module(module)
        else:
            name = importlib.import_module(spec).__name__
    except Exception as err:
        sys.modules.pop(Path(spec).stem if spec.endswith(".py") else spec, None)
        raise PluginError(f"plugin {spec!r} failed to load: {type(err).__name__}: {err}") from err
    LOADED[spec] = name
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


def recorded(out_root: Path) -> list[str]:
    """The plugins a sweep under ``out_root`` was started with (see the module docstring), read as
    data: parsed within bounds, never imported."""
    path = Path(out_root) / RECORD
    if not path.is_file():
        return []
    if path.stat().st_size > MAX_RECORD_BYTES:
        raise PluginError(f"{path} is {path.stat().st_size} bytes, over the {MAX_RECORD_BYTES} a plugin record can be")
    try:
        specs = json.loads(path.read_text()).get("plugins", [])
    except (ValueError, AttributeError) as err:
        raise PluginError(f'{path} is not a plugin record ({{"plugins": [...]}}): {err}') from None
    if not (isinstance(specs, list) and all(isinstance(s, str) for s in specs)):
        raise PluginError(f"{path}: its plugins are not a list of names")
    inside = files_inside(out_root, specs)
    if inside:
        raise PluginError(
            f"{path} names plugin files inside the results tree ({inside}); a results tree is data, "
            "not code: pass --plugin yourself"
        )
    return specs


def installed_modules() -> set[str]:
    """The modules that installed distributions declare as entry points of the package's groups."""
    from importlib import metadata

    return {ep.value.split(":")[0] for group in GROUPS for ep in metadata.entry_points(group=group)}


def not_given(out_root: Path, specs: list[str]) -> list[str]:
    """The plugins recorded under ``out_root`` that are neither among ``specs`` (this command's
    ``--plugin``, resolved) nor installed as an entry point: a resume that would need them, and
    must not import them on the tree's word."""
    installed = installed_modules()
    return [s for s in recorded(out_root) if s not in specs and s not in installed]


def record(out_root: Path, specs: list[str]) -> list[str]:
    """Remember a sweep's plugins beside its runs, merged with those recorded before; returns all."""
    from stairbench.benchmark.store import atomic_write

    merged = list(dict.fromkeys(recorded(out_root) + list(specs)))
    if merged:
        Path(out_root).mkdir(parents=True, exist_ok=True)
        atomic_write(Path(out_root) / RECORD, json.dumps({"plugins": merged}, indent=2).encode())
    return merged
