"""Atomic file replacement: a crash leaves either the old file or the new one, never a mix."""
from __future__ import annotations

import contextlib
import os
import tempfile


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically: a temporary file in the same directory,
    ``fsync``, ``os.replace`` over the old file, ``fsync`` of the directory. The directory is
    created when missing."""
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    descriptor, temporary = tempfile.mkstemp(prefix=os.path.basename(path) + ".", suffix=".tmp",
                                             dir=directory)
    try:
        with os.fdopen(descriptor, "w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise
    fsync_directory(directory)


def fsync_directory(directory: str | os.PathLike) -> None:
    """Make a rename in ``directory`` durable (POSIX; a no-op where directories cannot be opened)."""
    try:
        descriptor = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        with contextlib.suppress(OSError):
            os.fsync(descriptor)
    finally:
        os.close(descriptor)


def set_aside(path: str | os.PathLike) -> str:
    """Move an unreadable file out of the way as ``<path>.corrupt`` (replacing an older one) and
    return that name; ``OSError`` when it cannot be moved."""
    corrupt = os.fspath(path) + ".corrupt"
    os.replace(path, corrupt)
    return corrupt
