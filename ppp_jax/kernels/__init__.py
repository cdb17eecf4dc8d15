"""The JAX kernels: the only package that imports jax. See :class:`JaxBackend`."""

from __future__ import annotations

import logging
import os
from pathlib import Path

import jax

# "Unable to initialize backend tpu" is noise on machines without one
logging.getLogger("jax._src.xla_bridge").setLevel(logging.WARNING)

# Persistent compilation cache: a sweep's later processes reuse the compiled kernels.
jax.config.update("jax_compilation_cache_dir",
                  os.environ.get("PPP_JAX_CACHE", str(Path.home() / ".cache" / "ppp_jax" / "jax")))
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)

from .backend import JaxBackend  # noqa: E402

__all__ = ["JaxBackend"]
