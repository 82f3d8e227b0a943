"""FFT lengths that pocketfft (numpy.fft and scipy.fft alike) transforms fastest.

``next_fast_len(n, real)`` is ``scipy.fft.next_fast_len``: the smallest length >= n whose
prime factors are 2, 3 and 5 (real transforms) or 2, 3, 5, 7 and 11 (complex), without
importing scipy.fft (0.2-0.3 s of a process's start-up). Shared by the simulator and the
diagnosis; ``tests/gear_msgs_py/test_fft_sizes.py`` compares it with scipy's.
"""

from __future__ import annotations

import functools

__all__ = ['next_fast_len']

_REAL_FACTORS = (2, 3, 5)
_COMPLEX_FACTORS = (2, 3, 5, 7, 11)


def next_fast_len(target: int, real: bool = False) -> int:
    """Smallest n >= ``target`` whose prime factors are all in pocketfft's fast radices.

    Parameters
    ----------
    target : int
        Minimum length, >= 1.
    real : bool
        Real-input transform (radices 2, 3, 5) or complex (2, 3, 5, 7, 11).
    """
    target = int(target)
    if target < 1:
        msg = f'target={target}: expected a length >= 1'
        raise ValueError(msg)
    return _smallest_fast_length(target, bool(real))


@functools.lru_cache(maxsize=512)
def _smallest_fast_length(target: int, real: bool) -> int:
    # A stream asks for the same few lengths window after window, and the search below can
    # step through hundreds of candidates (0.3 ms at some lengths): each is searched once.
    factors = _REAL_FACTORS if real else _COMPLEX_FACTORS
    n = target
    while True:
        rest = n
        for p in factors:
            while rest % p == 0:
                rest //= p
        if rest == 1:
            return n
        n += 1
