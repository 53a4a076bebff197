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

from ..errors import OutputError, OutputUsageError


def check_output_dir(out_dir: Path) -> None:
    """Refuse, before any work, an output directory that cannot be written."""
    p = Path(out_dir)
    probe = p
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    why = None
    if probe.exists() and not probe.is_dir():
        why = f"{probe}: output directory is a file, not a directory"
    elif not os.access(probe, os.W_OK | os.X_OK):
        why = f"{probe}: output directory is not writable (give a directory you can write to with --out)"
    if why:
        raise OutputUsageError(why, file=probe)


def _output_error(exc: OSError, where: Path) -> OutputError:
    path = exc.filename or where
    what = "the disk is full" if exc.errno == errno.ENOSPC else (exc.strerror or str(exc))
    return OutputError(f"{path}: cannot write the results: {what}", file=path)


@contextlib.contextmanager
def staged(final: Path):
    """Yield a staging directory to write into; :func:`publish` it, or it is removed on leaving."""
    final = Path(final)
    _not_in_the_way(final)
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


def _not_in_the_way(final: Path) -> None:
    """Refuse to replace anything but a directory of results: a file (or a link) where a flight's results
    directory goes is the user's, not ours, and was moved aside silently."""
    if final.is_symlink() or (final.exists() and not final.is_dir()):
        raise OutputUsageError(f"{final}: is a file, not a flight's results directory: nothing was replaced (move it, "
                               "or give another --out)", file=final)


def publish(staging: Path, final: Path) -> None:
    """Replace ``final`` (if any) by ``staging``: two renames, the old directory then removed."""
    final = Path(final)
    _not_in_the_way(final)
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


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, someone else's
        return True
    return True


def recover(parent: Path) -> list[str]:
    """Undo what a killed run left in ``parent``; what was done, in words.

    A run killed inside :func:`publish`, between its two renames, leaves the
    previous results as ``.<name>.old-<pid>`` and no ``<name>``: they are put
    back.  Staging directories ``.<name>.tmp-<pid>`` of a process that is gone
    are removed, and so are ``.old-`` copies whose directory is in place.  The
    directories of a live process are left alone.
    """
    done: list[str] = []
    parent = Path(parent)
    if not parent.is_dir():
        return done
    for p in sorted(parent.glob(".*.old-*")) + sorted(parent.glob(".*.tmp-*")):
        name, _, pid = p.name[1:].rpartition(".old-" if ".old-" in p.name else ".tmp-")
        if not pid.isdigit() or _pid_alive(int(pid)) and int(pid) != os.getpid():
            continue
        final = parent / name
        if ".old-" in p.name and not final.exists():
            os.replace(p, final)
            done.append(f"{final.name}: previous results restored from an interrupted run")
        elif p.is_dir():
            shutil.rmtree(p, ignore_errors=True)
            done.append(f"{p.name}: left by an interrupted run, removed")
    return done


__all__ = ["check_output_dir", "staged", "publish", "recover"]
