"""A world's backends, stated once: name -> lazy factory, the module it needs and its install extra.

Each world fills one :class:`BackendRegistry` with the backends it supports, fastest on a CPU first
(the pushing world's in :mod:`ppp_jax.backends`, the tabletop world's in
:mod:`ppp_jax.tabletop.motion`). The registry is also the sequence of those names, so it is what a
world hands to :func:`ppp_jax.budget.resolve_backend` and :func:`ppp_jax.budget.default_backend`: ``auto``
resolves among that world's backends only. A factory imports its backend's module when first
called, so a registry costs no import of jax or numba.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class BackendEntry:
    """One backend of a world: ``factory()`` builds it; ``module`` is what it imports (None: only the
    package's dependencies), ``extra`` the ``pip install '.[extra]'`` that brings that module."""

    name: str
    factory: Callable[[], Any]
    module: str | None = None
    extra: str | None = None


#: What each backend name needs, over every registry built in this process: one name means one
#: backend kind in every world (a test checks the registries agree), so a name alone can be checked.
_NEEDS: dict[str, tuple[str | None, str | None]] = {}


@dataclass(frozen=True)
class BackendRegistry(Sequence[str]):
    """A world's backends (a sequence of their names, fastest on a CPU first), each built once a
    process by :meth:`get`."""

    world: str
    entries: tuple[BackendEntry, ...]
    _built: dict[str, Any] = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for e in self.entries:
            needs = _NEEDS.setdefault(e.name, (e.module, e.extra))
            if needs != (e.module, e.extra):
                raise ValueError(f"backend {e.name!r} of the {self.world} world needs {needs}, not both")

    def __getitem__(self, index):  # type: ignore[override] - an int or a slice, as a tuple takes
        return tuple(e.name for e in self.entries)[index]

    def __len__(self) -> int:
        return len(self.entries)

    def __iter__(self) -> Iterator[str]:
        return (e.name for e in self.entries)

    def entry(self, name: str) -> BackendEntry:
        """The entry called ``name``; ValueError naming this world's backends otherwise."""
        for e in self.entries:
            if e.name == name:
                return e
        raise ValueError(f"unknown backend {name!r}: expected one of {', '.join(self)}")

    def get(self, name: str) -> Any:
        """The process's backend called ``name`` (built on first use, then shared: a sweep's jobs
        share its compiled kernels); ImportError when its optional extra is missing."""
        if name not in self._built:
            self._built[name] = self.entry(name).factory()
        return self._built[name]


def needs(name: str) -> tuple[str | None, str | None]:
    """The module backend ``name`` imports and the extra that installs it (both None when it needs
    nothing beyond the dependencies, or when no registry of this process names it)."""
    return _NEEDS.get(name, (None, None))
