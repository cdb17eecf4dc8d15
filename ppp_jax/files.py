"""File helpers: atomic writes (a reader never sees half a file, a failed write leaves nothing behind)
and UTF-8 text reads whose failures are one-line InputErrors naming the file and position."""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path

from .errors import InputError

PathLike = str | os.PathLike


def atomic_write(path: str | os.PathLike, write: Callable[[str], object]) -> Path:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then rename it onto ``path``.

    The file keeps the mode of the file it replaces (or gets ``0666 & ~umask``). On any error the
    temporary file is removed and an existing ``path`` is left untouched.
    """
    target = Path(path)
    if target.exists():
        mode = stat.S_IMODE(target.stat().st_mode)
    else:
        umask = os.umask(0)
        os.umask(umask)
        mode = 0o666 & ~umask
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return target


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    return atomic_write(path, lambda tmp: Path(tmp).write_bytes(data))


def read_text(path: PathLike) -> str:
    """The UTF-8 text of ``path`` (a leading BOM dropped)."""
    source = str(path)
    try:
        data = Path(path).read_bytes()
    except OSError as err:
        raise InputError(f"cannot read the file: {err.strerror or err}", source) from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        line = data.count(b"\n", 0, err.start) + 1
        col = err.start - data.rfind(b"\n", 0, err.start)
        raise InputError(f"not UTF-8 text ({err.reason})", source, line, col) from None


def write_text_atomic(path: PathLike, text: str) -> None:
    """Write ``text`` atomically to ``path``; an encoding or OS failure is an InputError."""
    source = str(path)
    try:
        data = text.encode("utf-8")
    except UnicodeEncodeError as err:
        raise InputError(f"cannot be written as UTF-8 ({err.reason})", source) from None
    try:
        atomic_write_bytes(path, data)
    except OSError as err:
        raise InputError(f"cannot write the file: {err.strerror or err}", source) from None


def split_lines(text: str) -> list[str]:
    """Lines of ``text`` split at ``\\n`` only (so numbers match editors), ``\\r`` endings dropped."""
    return [line.removesuffix("\r") for line in text.split("\n")]


def make_dir(path: PathLike) -> Path:
    """``path`` as a directory, created if need be (InputError if it cannot be)."""
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(f"cannot create the directory: {err.strerror or err}", str(out)) from None
    return out
