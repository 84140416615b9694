"""Physics backends.  Importing this package registers the built-in engines, in the order they
were added (MuJoCo, PyBullet, DART), then the plugins' (entry-point group ``stairbench.backends``)."""

from stairbench.backends import mujoco as _mujoco  # noqa: F401  (registers "mujoco")

# isort: split
from stairbench.backends import pybullet as _pybullet  # noqa: F401  (registers "pybullet")

# isort: split
from stairbench.backends import dart as _dart  # noqa: F401  (registers "dart")
from stairbench.backends.base import BACKENDS, Backend, Contacts, Pose, make_backend, register_backend
from stairbench.core.entry_points import load_entry_points

__all__ = ["BACKENDS", "Backend", "Contacts", "Pose", "make_backend", "register_backend"]

load_entry_points("stairbench.backends")
