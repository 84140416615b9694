"""One registry type: named things of one kind, each registered once, looked up with an error that
lists what is valid.

Every registry of the package is an instance: backends, rewards, noise levels, learners and tasks.
Their ``register_*`` functions are the plugin API; each checks what its kind needs and then calls
:meth:`Registry.add`, so a name is checked, a clash refused and an unknown name reported one way.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator, MutableMapping
from typing import Any, Generic, TypeVar

from stairbench.core.provenance import origin

T = TypeVar("T")


class UnknownNameError(KeyError, ValueError):
    """A name no registry entry has.  A ``ValueError`` for callers, and a ``KeyError`` so that the
    registry is a mapping (``registry.get(name)`` gives ``None``); numpy's ``AxisError`` is both too."""

    def __str__(self) -> str:
        return str(self.args[0])


def check_name(kind: str, name: object) -> None:
    """A registered name is a path component of every run directory: a non-empty string without
    '/' or whitespace.  Hyphens are allowed; conditions are parsed with the registries."""
    if not (isinstance(name, str) and name and "/" not in name and not any(c.isspace() for c in name)):
        raise ValueError(f"{kind} name {name!r} must be a non-empty string without '/' or whitespace")


def caller_module(depth: int = 2) -> str:
    """The module of the function ``depth`` frames up: who called a ``register_*`` function."""
    return sys._getframe(depth).f_globals.get("__name__", "?")


class Registry(MutableMapping[str, T], Generic[T]):
    """``kind``'s registered items by name, a mapping from name to item.

    ``add`` refuses a second item under a taken name unless it comes from the same module and has
    the same ``identity`` (default: the item itself), so that re-importing a module is harmless and
    two plugins cannot silently replace each other.  ``describe(item)`` adds to the clash message.
    Item assignment replaces an entry as a dict's does (tests swap an engine so); it checks the name.
    """

    def __init__(
        self,
        kind: str,
        plural: str | None = None,
        *,
        identity: Callable[[T], Any] = lambda item: item,
        describe: Callable[[T], str] = lambda item: "",
    ):
        self.kind, self.plural = kind, plural or f"{kind}s"
        self._identity, self._describe = identity, describe
        self._items: dict[str, T] = {}
        self._modules: dict[str, str] = {}

    def add(self, name: str, item: T, module: str) -> T:
        check_name(self.kind, name)
        if name in self._items:
            old, old_module = self._items[name], self._modules[name]
            if old_module != module or self._identity(old) != self._identity(item):
                raise ValueError(
                    f"{self.kind} {name!r} is registered twice: by {origin(old_module)}"
                    f"{self._describe(old)} and by {origin(module)}{self._describe(item)}"
                )
        self._items[name], self._modules[name] = item, module
        return item

    def require(self, name: str) -> None:
        """Raise the unknown-name error, which lists the valid names, unless ``name`` is registered."""
        if name not in self._items:
            raise UnknownNameError(f"unknown {self.kind} {name!r}; valid {self.plural}: {self.listing()}")

    def __getitem__(self, name: str) -> T:
        self.require(name)
        return self._items[name]

    def __setitem__(self, name: str, item: T) -> None:
        check_name(self.kind, name)
        self._items[name] = item
        self._modules[name] = getattr(item, "__module__", None) or caller_module()

    def __delitem__(self, name: str) -> None:
        self.require(name)
        del self._items[name], self._modules[name]

    def __contains__(self, name: object) -> bool:
        return name in self._items

    def __iter__(self) -> Iterator[str]:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def listing(self) -> str:
        return ", ".join(sorted(self._items))

    def module(self, name: str) -> str:
        """The module that registered ``name``."""
        self.require(name)
        return self._modules[name]
