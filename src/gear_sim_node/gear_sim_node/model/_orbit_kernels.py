"""Compiled kernel of the periodic steady state (numba): samples of a tabulated period.

Called through :data:`gear_sim_node.model.kernels.KERNELS` (compiled ahead of time where
built, else by numba with ``cache=True``); :meth:`gear_sim_node.model.periodic_orbit.
PeriodicOrbit.samples` is its Python interface.
"""

from __future__ import annotations

import numba

__all__ = ['orbit_samples']


@numba.njit(cache=True, error_model='numpy')
def orbit_samples(table, phases, pad, pitches, turns0, per_sample, out):  # pragma: no cover
    # table[q] holds the output at position q / phases - pad samples after the nominal angle
    # 0 (one period, ``pitches`` pitches, is pitches / per_sample samples, not a whole
    # number). Sample n of ``out`` is at turns0 + n per_sample pitches, reduced by whole
    # periods exactly as the integrator reduces its running angle by whole revolutions (so
    # that one angle always has one position), over the pitches per sample. Four-point
    # Lagrange interpolation (nodes i - 1 .. i + 2).
    # Products with the inverses and a truncation (t >= 0), not divisions and math.floor
    # (a libm call here): the position of an angle is still one number (the same operations
    # on the same t), at two thirds of the cost (43.5 against 64.7 us per 4096 samples).
    kf = float(phases)
    zf = float(pitches)
    inv_z = 1.0 / zf
    to_q = kf / per_sample
    q_pad = pad * kf
    for n in range(out.shape[0]):
        t = turns0 + n * per_sample  # >= 0: truncation is the floor
        t -= zf * int(t * inv_z)
        q = t * to_q + q_pad
        i = int(q)
        u = q - i
        um = u - 1.0
        u2 = u - 2.0
        up = u + 1.0
        out[n] = ((-u * um * u2 / 6.0) * table[i - 1] + (up * um * u2 * 0.5) * table[i]
                  - (up * u * u2 * 0.5) * table[i + 1] + (up * u * um / 6.0) * table[i + 2])
