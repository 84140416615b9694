"""Entry points of installed plugins, loaded when a registry's package is first imported.

The groups are ``stairbench.rewards``, ``stairbench.noise``, ``stairbench.backends``,
``stairbench.learners``, ``stairbench.tasks`` and ``stairbench.robots``; each entry names a
module (or ``module:attr``) whose import registers what it defines.  Each registry's package (for
robots, :mod:`stairbench.core.robots`) calls :func:`load_entry_points` for its group at the end of
its import, so the driver, spawned pool workers and Ray workers all see the same registries.
This module imports nothing of the package, so that every registry can use it.
"""

from __future__ import annotations

from importlib import metadata

GROUPS = (
    "stairbench.rewards",
    "stairbench.noise",
    "stairbench.backends",
    "stairbench.learners",
    "stairbench.tasks",
    "stairbench.robots",
)
LOADED: dict[str, str] = {}  # plugin key (an entry point, or a --plugin spec) -> what was loaded


class PluginError(ValueError):
    """A plugin that could not be loaded."""


def load_entry_points(group: str) -> None:
    """Import every module that an installed distribution declares in ``group``."""
    for ep in metadata.entry_points(group=group):
        key = f"{group}:{ep.name}"
        if key in LOADED:
            continue
        LOADED[key] = ep.value
        dist = f"{ep.dist.name} {ep.dist.version}" if ep.dist else "an unknown distribution"
        try:
            ep.load()
        except Exception as err:
            raise PluginError(
                f"plugin {ep.name!r} ({ep.value}) of {dist}, entry point group {group}, failed to "
                f"load: {type(err).__name__}: {err}"
            ) from err
