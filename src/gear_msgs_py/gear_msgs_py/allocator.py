"""Keep freed memory in the process: glibc's malloc set for a stream of large temporaries.

Every window of the diagnosis allocates and frees dozens of arrays of 0.5-1 MB (spectra of
65,536 samples, band signals, envelopes). glibc serves blocks above its mmap threshold
(128 KiB at start, raised dynamically up to 32 MiB) with a fresh ``mmap`` and returns them
with ``munmap`` on free, and trims the top of the heap once more than its trim threshold is
free; either way the next window's arrays land on new pages, and every new page is a page
fault. On a virtual machine a fault costs microseconds: ``bandpass_analytic`` of 65,536
samples took 5.0 ms with the defaults and 1.7 ms with the setting below in a loop that frees
its results (a microbenchmark on this suite's 2-core VM), and ``diag_node`` streaming the
simulator reported ``processing_time_s`` p95 44.2 / 44.5 ms (first / second half) with the
defaults against 34.9 / 35.8 ms with it, p50 alike (30.0 and 30.3 ms): medians of three
interleaved 60-s ``tools/soak.py`` runs per arm, ``bench/bench_allocator.py`` (README).

:func:`retain_freed_memory` sets, with ``mallopt``:

* ``M_MMAP_THRESHOLD`` = 32 MiB (glibc's largest on 64-bit): blocks below it come from the
  heap, where a freed block is reused by the next allocation of its size;
* ``M_TRIM_THRESHOLD`` = 256 MiB: free memory at the top of the heap is kept up to that much.

The cost is that a process keeps its peak heap: the resident size stays at the largest
working set it had (a stream's windows all have the same size, so that is its steady state)
instead of falling between windows. The processes of this suite call it at start
(:func:`gear_msgs_py.node_runner.run_node` and the command-line tools); a library user's
process is left alone. It does nothing where the user has set the allocator already
(``MALLOC_MMAP_THRESHOLD_``, ``MALLOC_TRIM_THRESHOLD_``, or those tunables in
``GLIBC_TUNABLES``), when ``GEAR_MALLOC_TUNING=0``, or off glibc.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys

__all__ = ['MMAP_THRESHOLD_BYTES', 'TRIM_THRESHOLD_BYTES', 'retain_freed_memory']

#: ``mallopt`` parameter numbers (glibc ``malloc.h``).
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
#: Blocks below this come from the heap (glibc's maximum on 64-bit, HEAP_MAX_SIZE / 2).
MMAP_THRESHOLD_BYTES = 32 * 2**20
#: Free memory at the top of the heap kept for reuse, up to this much.
TRIM_THRESHOLD_BYTES = 256 * 2**20
#: Environment variables by which a user has chosen the allocator's behaviour already.
_USER_VARIABLES = ('MALLOC_MMAP_THRESHOLD_', 'MALLOC_TRIM_THRESHOLD_')
_USER_TUNABLES = ('glibc.malloc.mmap_threshold', 'glibc.malloc.trim_threshold')


def _user_chose() -> bool:
    if os.environ.get('GEAR_MALLOC_TUNING', '1').strip() == '0':
        return True
    if any(name in os.environ for name in _USER_VARIABLES):
        return True
    tunables = os.environ.get('GLIBC_TUNABLES', '')
    return any(name in tunables for name in _USER_TUNABLES)


def retain_freed_memory() -> bool:
    """Set glibc's mmap and trim thresholds (see the module docstring); whether they were set.

    Returns
    -------
    bool
        ``True`` when both ``mallopt`` calls succeeded; ``False`` when the user chose the
        allocator's settings, ``GEAR_MALLOC_TUNING=0``, or the C library has no glibc
        ``mallopt`` (not Linux, or musl, whose ``mallopt`` refuses).
    """
    if _user_chose() or not sys.platform.startswith('linux'):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library('c') or 'libc.so.6')
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES) == 1
                and mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES) == 1)
