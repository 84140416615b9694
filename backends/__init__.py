"""Physics backends.  Importing this package registers the built-in engines."""

from stairbench.backends import mujoco as _mujoco  # noqa: F401  (registers "mujoco")
from stairbench.backends.base import BACKENDS, Backend, Contacts, Pose, make_backend, register_backend

__all__ = ["BACKENDS", "Backend", "Contacts", "Pose", "make_backend", "register_backend"]
from stairbench.backends import dart as _dart  # noqa: F401  (registers "dart")
from stairbench.backends import pybullet as _pybullet  # noqa: F401  (registers "pybullet")
from stairbench.core.entry_points import load_entry_points

load_entry_points("stairbench.backends")
