"""Expensive fixtures computed once per test run, shared by the pytest-xdist workers.

A session fixture is built once per *worker* (``make test`` runs two), and several modules ran the
same flight again and again.  :func:`once` builds a value in a directory of the run's base
temporary directory (the one the workers share), under an exclusive file lock: the first worker to
ask builds it, the others wait for the lock and read the pickled value.  Every run starts from an
empty base directory, so a value is never carried over from an older checkout or run.
"""
from __future__ import annotations

import fcntl
import os
import pickle
import shutil
from collections.abc import Callable
from pathlib import Path


def shared_root(tmp_path_factory) -> Path:
    """The directory every worker of this test run sees (the base temporary directory's parent under xdist)."""
    base = tmp_path_factory.getbasetemp()
    return (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "once"


def once(tmp_path_factory, key: str, build: Callable[[Path], object]):
    """``build(directory)``'s value, computed by one worker of this run and read by the others.

    ``key`` names the value (it says what inputs it is made from, e.g. ``"run8"``); ``build`` writes what it
    needs into the empty ``directory`` it is given and returns a picklable value.  A build that raises
    leaves nothing behind: the next caller builds again (and fails the same way, in its own test).
    """
    root = shared_root(tmp_path_factory)
    root.mkdir(parents=True, exist_ok=True)
    d, value = root / key, root / f"{key}.pkl"
    with open(root / f"{key}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file is closed, also if this process dies
        if not value.is_file():
            shutil.rmtree(d, ignore_errors=True)
            d.mkdir()
            tmp = root / f"{key}.pkl.part"
            tmp.write_bytes(pickle.dumps(build(d)))
            tmp.replace(value)
        return pickle.loads(value.read_bytes())
