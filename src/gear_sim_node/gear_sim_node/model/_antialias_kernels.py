"""Compiled kernel of the anti-alias filter (numba).

The band-limiting residuals of the stiffness jumps, added to the samples around each jump
(see :mod:`.antialias`).

Called through :data:`gear_sim_node.model.kernels.KERNELS` (compiled ahead of time where
built, else by numba with ``cache=True``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ['add_jump_residuals']


@numba.njit(cache=True, fastmath={'contract', 'reassoc'})
def add_jump_residuals(corr, tau, xs, f_pp, y_pp, half_width, q):  # pragma: no cover - compiled
    # Jump at tau = n0 + phi: sample n0 + j (j = -W+1 .. W, m = j + W - 1) sits at
    # x = j - phi = m + (1 - phi) - W on the filter's axis, i.e. at table point m q + rho with
    # rho = (1 - phi) q: the same phase p = floor(rho) and weight w for every j, so the tables
    # by phase (JumpTables.polyphase) are read contiguously over m (vectorised).
    # The response Y (x >= 0) covers j >= 1 at m = W + (j - 1) with the same p and w.
    n_comp = xs.shape[1]
    n_m = 2 * half_width
    acc = np.empty(n_m)
    for i in range(tau.shape[0]):
        n0 = int(math.floor(tau[i]))
        phi = tau[i] - n0
        rho = (1.0 - phi) * q
        p = int(rho)
        w = rho - p
        if p >= q:  # phi == 0: point (m + 1) q, read as phase q of m
            p = q - 1
            w = 1.0
        v = 1.0 - w
        for m in range(n_m):
            acc[m] = 0.0
        for c in range(n_comp):
            xc = xs[i, c]
            lo = f_pp[p, c]
            hi = f_pp[p + 1, c]
            for m in range(n_m):
                acc[m] += xc * (v * lo[m] + w * hi[m])
            lo = y_pp[p, c]
            hi = y_pp[p + 1, c]
            for m in range(half_width):
                acc[half_width + m] -= xc * (v * lo[m] + w * hi[m])
        m_end = n_m
        if phi == 0.0:
            # The jump is at sample n0 itself (j = 0): it holds the value after the jump, so
            # its u Y term is Y(0); x = W (the support's end) is left out.
            for c in range(n_comp):
                acc[half_width - 1] -= xs[i, c] * y_pp[0, c, 0]
            m_end = n_m - 1
        base = n0 - half_width + 1
        for m in range(m_end):
            idx = base + m
            if 0 <= idx < corr.shape[0]:
                corr[idx] += acc[m]
