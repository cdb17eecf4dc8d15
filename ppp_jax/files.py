"""File helpers: atomic writes (a reader never sees half a file, a failed write leaves nothing behind)
and UTF-8 text reads whose failures are one-line InputErrors naming the file and position."""

from __future__ import annotations

import contextlib
import os
import socket
import stat
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from .errors import InputError

PathLike = str | os.PathLike


#: A temporary file of another host (or of the old ``.NAME.XXXX.tmp`` naming) is stale once it is
#: this old: its writer cannot be asked whether it still runs.
STALE_AGE_S = 3600.0


def _host() -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in socket.gethostname())[:32] or "host"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # e.g. EPERM: the process exists but is another user's
        return True
    return True


def remove_stale_temps(target: str | os.PathLike) -> list[Path]:
    """Remove our temporary files beside ``target`` whose writer is gone (a ``kill -9`` mid-write).

    Ours are ``.NAME.HOST-PID.XXXX.tmp``: stale when HOST is this host and PID is not running, or
    when older than :data:`STALE_AGE_S` (another host's, or an old ``.NAME.XXXX.tmp``). A live
    writer's file, this process's included, is never touched. Returns the files removed.
    """
    target = Path(target)
    prefix, here, now = f".{target.name}.", _host(), time.time()
    removed = []
    try:
        entries = list(os.scandir(target.parent))
    except OSError:
        return removed
    for entry in entries:
        name = entry.name
        if not (name.startswith(prefix) and name.endswith(".tmp")):
            continue
        tag = name[len(prefix) : -len(".tmp")].split(".")[0]
        host, _, pid = tag.rpartition("-")
        try:
            stale = (
                host == here and pid.isdigit() and int(pid) != os.getpid() and not _alive(int(pid))
            ) or now - entry.stat(follow_symlinks=False).st_mtime > STALE_AGE_S
            if stale:
                os.unlink(entry.path)
                removed.append(Path(entry.path))
        except OSError:  # gone meanwhile, or not ours to remove
            continue
    return removed


def write_error(err: OSError, path: str | os.PathLike) -> InputError:
    """The one-line InputError for an OS failure writing ``path`` (naming a missing folder)."""
    parent = Path(path).parent
    why = err.strerror or str(err)
    if isinstance(err, FileNotFoundError) and not parent.exists():
        why += f" (the folder {str(parent)!r} does not exist)"
    elif isinstance(err, NotADirectoryError) or (parent.exists() and not parent.is_dir()):
        why += f" ({str(parent)!r} is not a folder)"
    return InputError(f"cannot write the file: {why}", str(path))


def atomic_write(path: str | os.PathLike, write: Callable[[str], object]) -> Path:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then rename it onto ``path``.

    The file keeps the mode of the file it replaces (or gets ``0666 & ~umask``). On any error the
    temporary file is removed and an existing ``path`` is left untouched; an OS error (no such
    folder, no permission, disk full) is raised as a one-line InputError naming ``path``. Stale
    temporary files of an earlier, killed write to ``path`` are removed first.
    """
    target = Path(path)
    try:
        remove_stale_temps(target)
        if target.exists():
            mode = stat.S_IMODE(target.stat().st_mode)
        else:
            umask = os.umask(0)
            os.umask(umask)
            mode = 0o666 & ~umask
        fd, tmp = tempfile.mkstemp(
            prefix=f".{target.name}.{_host()}-{os.getpid()}.", suffix=".tmp", dir=target.parent
        )
        os.close(fd)
    except OSError as err:
        raise write_error(err, path) from None
    try:
        write(tmp)
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except BaseException as err:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(err, OSError):
            raise write_error(err, path) from None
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
    atomic_write_bytes(path, data)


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
