"""Compiled loops of the mesh residual's phase grid (private; see :mod:`.residual`).

The residual spreads every sample onto a grid of ``PHASE_GRID`` points per mesh period by
linear interpolation and reads the periodic part back the same way. In numpy each of those
passes is several whole-window temporaries (the phase, its cell and fraction, two weighted
``bincount`` and two gathers) and the phase geometry had to be cached per (N, fs, f_m), which
missed on every window whose speed is refined. Here each pass is one loop over the samples
that computes a sample's phase where it is used.

No ``fastmath``: the loops perform numpy's operations in numpy's order (the phase
``i * (f_m / fs)``, its fractional part ``t - floor(t)``, the products and sums of
``bincount`` in sample order, the interpolation ``(1 - frac) p[c] + frac p[c + 1]``), so the
residual is the same bit for bit (``tests/gear_diag_node/test_residual.py``).

Called through :data:`gear_diag_node.dsp.kernels.KERNELS`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ['phase_grid_read', 'phase_grid_spread']


@njit(cache=True, nogil=True, inline='always')
def _cell_and_fraction(i: int, cycles_per_sample: float, m: int) -> tuple[int, float]:
    """Grid cell and fraction of sample ``i``'s phase on a grid of ``m`` points per cycle."""
    t = i * cycles_per_sample
    u = (t - math.floor(t)) * m
    cell = min(int(math.floor(u)), m - 1)
    return cell, u - cell


@njit(cache=True, nogil=True)
def phase_grid_spread(y: np.ndarray, w: np.ndarray, cycles_per_sample: float,
                      lower: np.ndarray, upper: np.ndarray) -> None:
    """Spread ``w * y`` onto the phase grid: the adjoint of linear interpolation.

    ``lower[c]`` receives ``w_n y_n (1 - frac_n)`` and ``upper[c]`` ``w_n y_n frac_n`` of
    every sample ``n`` in cell ``c`` (both overwritten); the grid is then
    ``lower + roll(upper, 1)``. ``cycles_per_sample`` is ``f_m / fs``; the grid size is
    ``lower.shape[0]``.
    """
    m = lower.shape[0]
    lower[:] = 0.0
    upper[:] = 0.0
    for i in range(y.shape[0]):
        cell, frac = _cell_and_fraction(i, cycles_per_sample, m)
        wy = w[i] * y[i]
        lower[cell] += wy * (1.0 - frac)
        upper[cell] += wy * frac


@njit(cache=True, nogil=True)
def phase_grid_read(y: np.ndarray, periodic: np.ndarray, cycles_per_sample: float,
                    out: np.ndarray) -> None:
    """``out_n = y_n - p(phase_n)``, ``p`` read from the grid ``periodic`` by linear interpolation.

    The grid is periodic (the point after the last is the first); ``out`` may be ``y``.
    """
    m = periodic.shape[0]
    for i in range(y.shape[0]):
        cell, frac = _cell_and_fraction(i, cycles_per_sample, m)
        nxt = cell + 1 if cell + 1 < m else 0
        out[i] = y[i] - ((1.0 - frac) * periodic[cell] + frac * periodic[nxt])
