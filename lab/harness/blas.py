"""One BLAS and OpenMP thread in every process that computes a job, whatever the environment.

A multi-threaded BLAS splits a product's sums across threads, so its last bits depend on the
thread count, and a learning run amplifies them: the same seed gave other records without
``OPENBLAS_NUM_THREADS=1`` than with it, and under ``--jobs 1`` (the main process, all cores)
than in joblib's workers (which joblib limits itself). The lab's matrices are small and its
parallelism comes from jobs, so one thread is also the fast choice. ``threadpoolctl`` limits the
libraries loaded when the block starts: numpy's and scipy's OpenBLAS are loaded first, so that
both are held.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from threadpoolctl import threadpool_limits


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """Run the block with every loaded BLAS and OpenMP pool at one thread."""
    import numpy.linalg  # noqa: F401  (numpy's OpenBLAS)
    import scipy.linalg  # noqa: F401  (scipy's own OpenBLAS, which numba's compiled kernels call too)

    with threadpool_limits(limits=1):
        yield
