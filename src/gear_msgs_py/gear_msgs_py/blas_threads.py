"""One BLAS thread per process unless the user asks for more.

Every process of this suite handles one stream (a simulator, a diagnosis, one command) and
its BLAS work is on tiny matrices: the model's 10 x 10 exponentials and products (the
matrix exponential of a stack runs LAPACK and BLAS per matrix). A multi-threaded BLAS
splits each of those across cores and spins waiting for its threads; on a machine whose cores
are shared with other processes (a monitoring box running eight gearboxes, or a loaded
build host) that costs far more than it gains: ``gear-sim synth --duration 1`` took 5.7 s
wall and 4.4 s CPU with two OpenBLAS threads against 1.7 s and 1.6 s with one, side by side
in one run of ``bench/bench_startup.py --blas-threads 2`` on a 2-core machine under a load
average of 5 (README, Benchmarks).

:func:`limit_blas_threads` sets ``OPENBLAS_NUM_THREADS`` (numpy's and scipy's OpenBLAS),
``MKL_NUM_THREADS`` and ``OMP_NUM_THREADS`` to 1 where they are unset, before numpy is
imported; a value the user set is kept, and once numpy is loaded it changes nothing.
"""

from __future__ import annotations

import os
import sys

__all__ = ['BLAS_THREAD_VARIABLES', 'limit_blas_threads']

#: Variables that size the thread pools of the BLAS builds numpy and scipy ship with.
BLAS_THREAD_VARIABLES: tuple[str, ...] = ('OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS',
                                          'OMP_NUM_THREADS')


def limit_blas_threads() -> bool:
    """Default the BLAS thread pools to one thread; whether it can still take effect.

    Returns
    -------
    bool
        ``False`` when numpy was imported already (its BLAS read the variables then).
    """
    for name in BLAS_THREAD_VARIABLES:
        os.environ.setdefault(name, '1')
    return 'numpy' not in sys.modules
