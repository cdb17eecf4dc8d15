"""Process-wide JAX settings, applied by :func:`configure`, never at import.

Importing :mod:`ppp_jax.kernels` changes nothing. The CLI and the Hydra job call :func:`configure`
(which only records the choice); :func:`ensure_configured` applies it, or the defaults, before the
first JAX kernel runs. jax is imported only then.
"""

from __future__ import annotations

import contextlib
import logging
import os
from pathlib import Path


def env_int(name: str, default: int) -> int:
    """A positive integer setting from the environment, with an error that names the variable."""
    text = os.environ.get(name)
    if text is None or not text.strip():
        return default
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise ValueError(f"environment variable {name}={text!r}: expected a positive integer")
    return value


def env_shares(name: str, default: tuple[float, ...]) -> tuple[float, ...]:
    """Increasing fractions in (0, 1] from the environment (``0.25,0.5,1``), ending with 1 (added if
    missing), with an error that names the variable; ``default`` when it is not set."""
    text = os.environ.get(name)
    if text is None or not text.strip():
        return default
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if not values or any(not 0 < v <= 1 for v in values) or list(values) != sorted(set(values)):
        raise ValueError(
            f"environment variable {name}={text!r}: expected increasing fractions in (0, 1], e.g. 0.25,0.5,1"
        )
    return values if values[-1] == 1 else (*values, 1.0)


#: Programs that compile faster than this are not written to the persistent cache.
MIN_CACHED_COMPILE_S = 0.1

#: The settings asked for by :func:`configure` and those applied to JAX, ``(devices, cache
#: directory or None)``; None before any.
REQUESTED: tuple[int, str | None] | None = None
APPLIED: tuple[int, str | None] | None = None


def default_cache() -> str:
    return os.environ.get("PPP_JAX_CACHE", str(Path.home() / ".cache" / "ppp_jax" / "jax"))


#: CPU devices unless ``PPP_JAX_DEVICES`` says otherwise (see :func:`configure`).
DEFAULT_DEVICES = 1


def requested_devices() -> int:
    """The CPU devices the environment asks for (``PPP_JAX_DEVICES``, else :data:`DEFAULT_DEVICES`)."""
    return env_int("PPP_JAX_DEVICES", DEFAULT_DEVICES)


def configure(devices: int | None = None, cache: str | Path | bool | None = None) -> None:
    """Choose JAX's process-wide settings; they are applied before the first kernel runs (at
    once if JAX kernels already ran). Cheap and idempotent: it imports nothing.

    ``devices``: CPU devices (default :func:`requested_devices`: ``PPP_JAX_DEVICES``, else one); more let independent queries
    run side by side on several cores, but every program then compiles once per device and each
    call pays a transfer (measured: the default sweep 53 s on 2 devices against 31 s on one, warm
    cache, this 2-core machine). It only takes effect before JAX's first computation (a process that
    already ran one keeps its devices). ``cache``: the persistent
    compilation cache directory, so a sweep's later processes reuse compiled kernels (default
    ``PPP_JAX_CACHE``, else ``~/.cache/ppp_jax/jax``; False for none).
    """
    global REQUESTED
    n = devices if devices is not None else requested_devices()
    if n < 1:
        raise ValueError(f"devices={n}: expected a positive integer")
    REQUESTED = (n, None if cache is False else str(default_cache() if cache in (None, True) else cache))
    if APPLIED is not None:
        ensure_configured()


def ensure_configured() -> None:
    """Apply the requested settings (the defaults if nobody called :func:`configure`) unless they
    are applied already; every JAX kernel call goes through here first."""
    global APPLIED
    if REQUESTED is None:
        configure()
    if APPLIED == REQUESTED:
        return
    import jax

    assert REQUESTED is not None
    devices, folder = REQUESTED
    with contextlib.suppress(RuntimeError, AttributeError):
        jax.config.update("jax_num_cpu_devices", devices)
    # "Unable to initialize backend tpu" is noise on machines without one
    logging.getLogger("jax._src.xla_bridge").setLevel(logging.WARNING)
    if folder is not None:
        jax.config.update("jax_compilation_cache_dir", folder)
        # every kernel (0.5-3 s to compile here), not the eager one-op programs (milliseconds)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", MIN_CACHED_COMPILE_S)
    from .compiles import install

    install()
    APPLIED = REQUESTED
