"""Compiled loop of the angle binning (private; see :class:`.tsa.AngleBinner`).

:meth:`AngleBinner.add` puts every sample into the angle bin of its revolution and sums it
there. In numpy that is a floor, two integer conversions, a key and one weighted ``bincount``
per channel, each a whole-segment temporary; here it is one loop over the samples.

No ``fastmath``: the loop performs numpy's operations in numpy's order (the revolution
``floor(a)``, the bin ``trunc((a - rev) * P)`` capped at ``P - 1``, the sums of ``bincount``
in sample order, channel by channel), so the bin sums are the same bit for bit
(``tests/gear_diag_node/test_tsa.py``).

Called through :data:`gear_diag_node.dsp.kernels.KERNELS`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ['bin_by_revolution']


@njit(cache=True, nogil=True)
def bin_by_revolution(values: np.ndarray, angle_rev: np.ndarray, first_rev: int,
                      sums: np.ndarray, count: np.ndarray) -> None:
    """Sum ``values`` into ``sums[c, r - first_rev, bin]`` and count the samples per bin.

    Parameters
    ----------
    values : numpy.ndarray
        ``(channels, n)`` samples.
    angle_rev : numpy.ndarray
        ``(n,)`` angles, rev (already offset to the bin edges), non-decreasing, every one in
        a revolution ``first_rev .. first_rev + n_rev - 1``.
    first_rev : int
        The revolution of ``angle_rev[0]``.
    sums : numpy.ndarray
        ``(channels, n_rev, P)`` float64, overwritten.
    count : numpy.ndarray
        ``(n_rev, P)`` int64, overwritten.
    """
    p = count.shape[1]
    sums[:] = 0.0
    count[:] = 0
    for i in range(angle_rev.shape[0]):
        rev = math.floor(angle_rev[i])
        b = min(int((angle_rev[i] - rev) * p), p - 1)
        r = int(rev) - first_rev
        count[r, b] += 1
        for c in range(values.shape[0]):
            sums[c, r, b] += values[c, i]
