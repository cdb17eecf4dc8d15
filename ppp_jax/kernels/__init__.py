"""The JAX kernels: the only package that imports jax. See :class:`JaxBackend`."""

from __future__ import annotations

import contextlib
import logging
import os
from pathlib import Path

import jax


def _host_devices() -> int:
    """CPU devices to expose: one per core (a batch's queries run side by side on them)."""
    wanted = os.environ.get("PPP_JAX_DEVICES")
    return max(1, int(wanted)) if wanted else max(1, min(len(os.sched_getaffinity(0)), 8))


# must precede any JAX computation; a caller that already ran one keeps its devices
with contextlib.suppress(RuntimeError):
    jax.config.update("jax_num_cpu_devices", _host_devices())

# "Unable to initialize backend tpu" is noise on machines without one
logging.getLogger("jax._src.xla_bridge").setLevel(logging.WARNING)

# Persistent compilation cache: a sweep's later processes reuse the compiled kernels.
jax.config.update("jax_compilation_cache_dir",
                  os.environ.get("PPP_JAX_CACHE", str(Path.home() / ".cache" / "ppp_jax" / "jax")))
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)

from .backend import JaxBackend  # noqa: E402

__all__ = ["JaxBackend"]
