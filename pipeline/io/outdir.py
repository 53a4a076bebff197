"""A flight's output directory, replaced as a whole.

All the files of one run (``margins.csv``, ``results.json``, the report and its
figures) are written into a staging directory beside the final one, which then
replaces the previous directory by two renames.  The output directory therefore
holds one complete run's results, or the previous complete run's, never a mix (a
``--no-report`` run leaves no stale report behind; a run killed at any moment
leaves the previous results); nothing of a failed run is left behind.  Faults of
the output (a directory that is a file, no permission, a full disk) are
:class:`~pipeline.errors.OutputError` naming the path.
"""
from __future__ import annotations

import contextlib
import errno
import os
import shutil
from pathlib import Path

from ..errors import OutputError


def check_output_dir(out_dir: Path) -> None:
    """Refuse, before any work, an output directory that cannot be written."""
    p = Path(out_dir)
    probe = p
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise OutputError(f"{probe}: output directory is a file, not a directory", file=probe)
    if not os.access(probe, os.W_OK | os.X_OK):
        raise OutputError(f"{probe}: output directory is not writable", file=probe)


def _output_error(exc: OSError, where: Path) -> OutputError:
    path = exc.filename or where
    what = "the disk is full" if exc.errno == errno.ENOSPC else (exc.strerror or str(exc))
    return OutputError(f"{path}: cannot write the results: {what}", file=path)


@contextlib.contextmanager
def staged(final: Path):
    """Yield a staging directory to write into; :func:`publish` it, or it is removed on leaving."""
    final = Path(final)
    staging = final.with_name(f".{final.name}.tmp-{os.getpid()}")
    try:
        shutil.rmtree(staging, ignore_errors=True)
        staging.mkdir(parents=True)
    except OSError as exc:
        raise _output_error(exc, staging) from None
    try:
        yield staging
    except OSError as exc:
        raise _output_error(exc, staging) from None
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def publish(staging: Path, final: Path) -> None:
    """Replace ``final`` (if any) by ``staging``: two renames, the old directory then removed."""
    final = Path(final)
    old = final.with_name(f".{final.name}.old-{os.getpid()}")
    try:
        if final.exists():
            os.replace(final, old)
        os.replace(staging, final)
    except OSError as exc:
        if old.exists() and not final.exists():  # put the previous results back
            os.replace(old, final)
        raise _output_error(exc, final) from None
    shutil.rmtree(old, ignore_errors=True)


__all__ = ["check_output_dir", "staged", "publish"]
