"""One BLAS thread for the numerical work on tiny matrices.

Method III and the exact loop spend their time in ``scipy.linalg.expm`` and
``numpy.linalg.eig`` on 6×6 matrices.  For those, the default OpenBLAS thread
pool costs far more than it gives: on a loaded 2-core machine each 6×6 ``expm``
is 10-200× slower with the pool (the methods stage of flight 8: 13.2 s against
0.28 s with one thread).  Results do not depend on it: one thread or several
compute the same floating-point operations on matrices this small.
"""
from __future__ import annotations

import contextlib


@contextlib.contextmanager
def single_blas_thread():
    """Limit BLAS / OpenMP to one thread for the duration (threadpoolctl; a no-op without it)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - a declared dependency; never fail a run over it
        yield
        return
    with threadpool_limits(limits=1):
        yield


__all__ = ["single_blas_thread"]
