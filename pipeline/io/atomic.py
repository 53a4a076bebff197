"""Atomic file writes: a reader sees the old file or the whole new one, never half a file.

The one writer every stage uses for its outputs (flight logs, truth sidecars,
results, reports).  The data go to a temporary file in the target's own
directory (so that the final rename never crosses a file system), which then
replaces the target with :func:`os.replace` (atomic on POSIX and Windows).
"""
from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

__all__ = ["atomic_write", "atomic_write_many"]


def atomic_write(path: str | os.PathLike, data: bytes | Callable[[Path], None]) -> Path:
    """Write ``path`` atomically, from bytes or with a writer function.

    Parameters
    ----------
    path : str or path-like
        The file to (re)place.  Its parent directory is created if needed.
    data : bytes or callable
        The file's content, or a function ``data(tmp)`` that writes the whole
        file at the temporary path ``tmp`` (a :class:`~pathlib.Path` in the same
        directory, already created and empty), e.g.
        ``lambda p: pq.write_table(table, p)``.

    Returns
    -------
    Path
        ``path``.

    Notes
    -----
    The temporary file is ``.<name>.<random>.tmp`` made with
    :func:`tempfile.mkstemp`; it is given mode 0o644 before the rename
    (``mkstemp`` makes it 0o600, and the outputs are for everyone).  On any
    failure (the writer raising, a full disk, an interrupt) the temporary file is
    removed, the exception propagates, and a previous file at ``path`` is left
    untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    tmp = Path(name)
    try:
        if callable(data):
            os.close(fd)
            fd = -1
            data(tmp)
        else:
            with os.fdopen(fd, "wb") as fh:
                fd = -1  # the file object owns (and closes) the descriptor now
                fh.write(data)
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; the outputs are for everyone
        os.replace(tmp, path)
    except BaseException:
        if fd >= 0:
            os.close(fd)
        tmp.unlink(missing_ok=True)
        raise
    return path


def atomic_write_many(files: dict[Path, bytes]) -> list[Path]:
    """Write several files that belong together (a log and its sidecar): every one or none of them.

    Parameters
    ----------
    files : dict
        ``{path: content}``; parent directories are created.

    Returns
    -------
    list of Path
        The paths, in order.

    Notes
    -----
    Every file is first written in full to its temporary file (as :func:`atomic_write` does); only when all are
    written are they renamed into place, one after the other.  A failure before the renames (the disk full, an
    interrupt) removes every temporary file and leaves each target as it was.
    """
    tmps: list[tuple[Path, Path]] = []
    try:
        for path, data in files.items():
            path = Path(path)
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
            tmps.append((Path(name), path))
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
            os.chmod(name, 0o644)
        for tmp, path in tmps:
            os.replace(tmp, path)
    except BaseException:
        for tmp, _ in tmps:
            tmp.unlink(missing_ok=True)
        raise
    return [path for _, path in tmps]
