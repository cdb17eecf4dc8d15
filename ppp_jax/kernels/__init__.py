"""The JAX kernels: the only package that jits (the tabletop world's kernel too). See :class:`JaxBackend`.

Importing it imports neither jax nor the kernels and changes no setting: :func:`configure` applies
JAX's process-wide settings (the CLI, the Hydra job and the first :class:`JaxBackend` call it).
"""

from __future__ import annotations

from .config import configure

__all__ = ["JaxBackend", "configure"]


def __getattr__(name: str):
    if name == "JaxBackend":
        from .backend import JaxBackend

        return JaxBackend
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
