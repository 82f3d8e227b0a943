"""Compiled kernel of the mesh excitation (numba).

A harmonic of the pinion angle at the step boundaries of a run, by the angle-addition
recurrence.

Called through :data:`gear_sim_node.model.kernels.KERNELS` (compiled ahead of time where
built, else by numba with ``cache=True``); :func:`gear_sim_node.model.excitation.harmonic` is
its Python interface.
"""

from __future__ import annotations

import math

import numba

__all__ = ['harmonic_recurrence']

#: Steps of the angle-addition recurrence between two direct sin/cos evaluations.
_RESTART = 64
#: Largest increment of q theta + phi (rad) the recurrence takes; larger ones restart it.
_MAX_TURN = 0.8
#: Taylor coefficients of sin(d)/d and cos(d) in powers of d^2 (from d^2 on).
_S = tuple((-1.0) ** k / math.factorial(2 * k + 1) for k in range(1, 8))
_C = tuple((-1.0) ** k / math.factorial(2 * k) for k in range(1, 9))


@numba.njit(cache=True, error_model='numpy')
def harmonic_recurrence(theta, omega, order, phase, amp, e, de):  # pragma: no cover - compiled
    # e = amp sin(x), de = (amp order) omega cos(x), x = order theta + phase. From one point to
    # the next x advances by d (the difference of two close floats: exact, or off by the
    # rounding of x itself near 0); sin/cos of x + d
    # follow from those of x and of d (Taylor polynomials, error < 1e-16 for |d| <= 0.8),
    # restarted from math.sin/cos every _RESTART points, so the rounding error stays ~1e-15.
    rate = amp * order
    s = 0.0
    c = 1.0
    x_prev = 0.0
    for i in range(theta.shape[0]):
        x = order * theta[i] + phase
        d = x - x_prev
        if i % _RESTART == 0 or not abs(d) <= _MAX_TURN:
            s = math.sin(x)
            c = math.cos(x)
        else:
            d2 = d * d
            sd = d * (1.0 + d2 * (_S[0] + d2 * (_S[1] + d2 * (_S[2] + d2 * (
                _S[3] + d2 * (_S[4] + d2 * (_S[5] + d2 * _S[6])))))))
            cd = 1.0 + d2 * (_C[0] + d2 * (_C[1] + d2 * (_C[2] + d2 * (
                _C[3] + d2 * (_C[4] + d2 * (_C[5] + d2 * (_C[6] + d2 * _C[7])))))))
            s, c = s * cd + c * sd, c * cd - s * sd
        x_prev = x
        e[i] = amp * s
        de[i] = rate * omega[i] * c
