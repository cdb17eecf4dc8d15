"""The JAX kernels: the only package that imports jax. See :class:`JaxBackend`."""

from __future__ import annotations

import contextlib
import logging
import os
from pathlib import Path

import jax

from .batch import env_int

# CPU devices: one per core, so a batch's independent queries run side by side. This must precede
# any JAX computation; a caller that already ran one (or an older JAX without the option) keeps its
# devices.
with contextlib.suppress(RuntimeError, AttributeError):
    jax.config.update("jax_num_cpu_devices", env_int("PPP_JAX_DEVICES", min(len(os.sched_getaffinity(0)), 8)))

# "Unable to initialize backend tpu" is noise on machines without one
logging.getLogger("jax._src.xla_bridge").setLevel(logging.WARNING)

# Persistent compilation cache: a sweep's later processes reuse the compiled kernels.
jax.config.update("jax_compilation_cache_dir",
                  os.environ.get("PPP_JAX_CACHE", str(Path.home() / ".cache" / "ppp_jax" / "jax")))
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)

from .backend import JaxBackend  # noqa: E402

__all__ = ["JaxBackend"]
