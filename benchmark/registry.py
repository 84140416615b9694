"""One registry type: named things of one kind, each registered once, looked up with an error that
lists what is valid.  The task registry is its first user; names are checked as every registry
checks them (``rewards.registry.check_name``).
"""

from __future__ import annotations

from typing import Generic, Iterator, TypeVar

from stairbench.rewards.registry import check_name

T = TypeVar("T")


class Registry(Generic[T]):
    """``kind``'s registered items by name; ``add`` refuses a second, different item under a taken name,
    naming the modules of both."""

    def __init__(self, kind: str, plural: str | None = None):
        self.kind, self.plural = kind, plural or f"{kind}s"
        self._items: dict[str, T] = {}
        self._modules: dict[str, str] = {}

    def add(self, name: str, item: T, module: str) -> T:
        check_name(self.kind, name)
        if name in self._items and self._items[name] != item:
            from stairbench.benchmark.provenance import origin

            raise ValueError(f"{self.kind} {name!r} is registered twice: by {origin(self._modules[name])} and by "
                             f"{origin(module)}")
        self._items[name], self._modules[name] = item, module
        return item

    def get(self, name: str) -> T:
        if name not in self._items:
            raise ValueError(f"unknown {self.kind} {name!r}; valid {self.plural}: {', '.join(sorted(self._items))}")
        return self._items[name]

    def module(self, name: str) -> str:
        """The module that registered ``name``."""
        self.get(name)
        return self._modules[name]

    def __contains__(self, name: object) -> bool:
        return name in self._items

    def __iter__(self) -> Iterator[str]:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def items(self):
        return self._items.items()
