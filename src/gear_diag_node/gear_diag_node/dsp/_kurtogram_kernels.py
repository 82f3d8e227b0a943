"""Compiled kernels of the Fast Kurtogram (numba).

The modulated polyphase filter banks of the tree, with the band kurtosis accumulated on the
way (see :mod:`.kurtogram`).

Called through :data:`gear_diag_node.dsp.kernels.KERNELS` (compiled ahead of time where
built, else by numba with ``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from gear_diag_node.dsp.kurtogram import _BLOCK, _FASTMATH, _MOMENT_RUN

__all__ = ['bank_kernel', 'real_kurtosis']


@njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _demodulate_split(x_re: np.ndarray, x_im: np.ndarray, real: bool, step: int, pad: int,
                      t_re: np.ndarray, t_im: np.ndarray, u_re: np.ndarray,
                      u_im: np.ndarray) -> None:
    """``u[p, pad + j] = x[step * j + p] * t[p, j % _BLOCK]``, ``u[p, :pad] = 0``.

    The polyphase components of the demodulated row, behind ``pad`` zeros, for ``step`` 2 or
    3 (a constant stride, all components in one loop: LLVM vectorises the strided loads as
    interleaved ones); ``x_im`` is not read when ``real``.
    """
    n_ph = u_re.shape[1] - pad
    u_re[:, :pad] = 0.0
    u_im[:, :pad] = 0.0
    u0r, u0i, u1r, u1i = u_re[0], u_im[0], u_re[1], u_im[1]
    u2r, u2i = u_re[step - 1], u_im[step - 1]
    t0r, t0i, t1r, t1i = t_re[0], t_im[0], t_re[1], t_im[1]
    t2r, t2i = t_re[step - 1], t_im[step - 1]
    one, two, three = np.uint64(1), np.uint64(2), np.uint64(3)
    for j0 in range(0, n_ph, _BLOCK):
        n = np.uint64(min(_BLOCK, n_ph - j0))
        src = np.uint64(step * j0)
        dst = np.uint64(pad + j0)
        if step == 2 and real:
            for t in range(n):
                a0 = x_re[src + two * t]
                a1 = x_re[src + two * t + one]
                u0r[dst + t] = a0 * t0r[t]
                u0i[dst + t] = a0 * t0i[t]
                u1r[dst + t] = a1 * t1r[t]
                u1i[dst + t] = a1 * t1i[t]
        elif step == 2:
            for t in range(n):
                a0 = x_re[src + two * t]
                a1 = x_re[src + two * t + one]
                b0 = x_im[src + two * t]
                b1 = x_im[src + two * t + one]
                u0r[dst + t] = a0 * t0r[t] - b0 * t0i[t]
                u0i[dst + t] = a0 * t0i[t] + b0 * t0r[t]
                u1r[dst + t] = a1 * t1r[t] - b1 * t1i[t]
                u1i[dst + t] = a1 * t1i[t] + b1 * t1r[t]
        elif real:
            for t in range(n):
                a0 = x_re[src + three * t]
                a1 = x_re[src + three * t + one]
                a2 = x_re[src + three * t + two]
                u0r[dst + t] = a0 * t0r[t]
                u0i[dst + t] = a0 * t0i[t]
                u1r[dst + t] = a1 * t1r[t]
                u1i[dst + t] = a1 * t1i[t]
                u2r[dst + t] = a2 * t2r[t]
                u2i[dst + t] = a2 * t2i[t]
        else:
            for t in range(n):
                a0 = x_re[src + three * t]
                a1 = x_re[src + three * t + one]
                a2 = x_re[src + three * t + two]
                b0 = x_im[src + three * t]
                b1 = x_im[src + three * t + one]
                b2 = x_im[src + three * t + two]
                u0r[dst + t] = a0 * t0r[t] - b0 * t0i[t]
                u0i[dst + t] = a0 * t0i[t] + b0 * t0r[t]
                u1r[dst + t] = a1 * t1r[t] - b1 * t1i[t]
                u1i[dst + t] = a1 * t1i[t] + b1 * t1r[t]
                u2r[dst + t] = a2 * t2r[t] - b2 * t2i[t]
                u2i[dst + t] = a2 * t2i[t] + b2 * t2r[t]


@njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _partial_sum(v_re: np.ndarray, v_im: np.ndarray, w: np.ndarray, off: np.ndarray,
                 n_taps: int, i0: int, n: int, o_re: np.ndarray, o_im: np.ndarray) -> None:
    """``o[t] = sum_a w[a] * v[off[a] + i0 + t]`` for ``t < n``: a real FIR on complex data.

    Four taps per pass over the block (then one per pass): contiguous loops on unsigned
    indices, which LLVM vectorises.
    """
    nn = np.uint64(n)
    w0, w1, w2, w3 = w[0], w[1], w[2], w[3]
    s0 = np.uint64(off[0] + i0)
    s1 = np.uint64(off[1] + i0)
    s2 = np.uint64(off[2] + i0)
    s3 = np.uint64(off[3] + i0)
    for t in range(nn):
        o_re[t] = w0 * v_re[s0 + t] + w1 * v_re[s1 + t] + w2 * v_re[s2 + t] + w3 * v_re[s3 + t]
        o_im[t] = w0 * v_im[s0 + t] + w1 * v_im[s1 + t] + w2 * v_im[s2 + t] + w3 * v_im[s3 + t]
    for a in range(4, n_taps):
        wa = w[a]
        s = np.uint64(off[a] + i0)
        for t in range(nn):
            o_re[t] += wa * v_re[s + t]
            o_im[t] += wa * v_im[s + t]


@njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _combine2(r_re: np.ndarray, r_im: np.ndarray, ph_re: np.ndarray, ph_im: np.ndarray,
              d_re: np.ndarray, d_im: np.ndarray, row: int, col: int, n: int) -> None:
    """Binary channels ``y_f = phase_f * sum_r j**(f r) R_r`` (P = 4) into ``d[row + f, col:]``.

    :math:`y_0 = (R_0 + R_2) + (R_1 + R_3)`, :math:`y_1 = (R_0 - R_2) + j (R_1 - R_3)`.
    """
    c = np.uint64(col)
    a0r, a0i, a1r, a1i = r_re[0], r_im[0], r_re[1], r_im[1]
    a2r, a2i, a3r, a3i = r_re[2], r_im[2], r_re[3], r_im[3]
    p0r, p0i, p1r, p1i = ph_re[0], ph_im[0], ph_re[1], ph_im[1]
    y0r, y0i, y1r, y1i = d_re[row], d_im[row], d_re[row + 1], d_im[row + 1]
    for t in range(np.uint64(n)):
        sr = a0r[t] + a2r[t]
        si = a0i[t] + a2i[t]
        tr = a1r[t] + a3r[t]
        ti = a1i[t] + a3i[t]
        dr = a0r[t] - a2r[t]
        di = a0i[t] - a2i[t]
        er = a1r[t] - a3r[t]
        ei = a1i[t] - a3i[t]
        zr = sr + tr
        zi = si + ti
        y0r[c + t] = zr * p0r[t] - zi * p0i[t]
        y0i[c + t] = zr * p0i[t] + zi * p0r[t]
        zr = dr - ei
        zi = di + er
        y1r[c + t] = zr * p1r[t] - zi * p1i[t]
        y1i[c + t] = zr * p1i[t] + zi * p1r[t]


@njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _combine3(r_re: np.ndarray, r_im: np.ndarray, ph_re: np.ndarray, ph_im: np.ndarray,
              d_re: np.ndarray, d_im: np.ndarray, row: int, col: int, n: int) -> None:
    r"""Ternary channels ``y_f = phase_f * sum_r w**(f r) R_r`` (P = 6) into ``d[row + f, col:]``.

    With :math:`\omega = e^{j \pi / 3}`, :math:`S_r = R_r + R_{r+3}` and
    :math:`\Delta_r = R_r - R_{r+3}`: :math:`y_0 = S_0 + S_1 + S_2`,
    :math:`y_1 = \Delta_0 + (\Delta_1 - \Delta_2) / 2 + j \frac{\sqrt 3}{2} (\Delta_1 + \Delta_2)`,
    :math:`y_2 = S_0 - (S_1 + S_2) / 2 + j \frac{\sqrt 3}{2} (S_1 - S_2)`.
    """
    h = np.float32(0.5)
    s3 = np.float32(math.sqrt(3.0) / 2.0)
    c = np.uint64(col)
    a0r, a0i, a1r, a1i = r_re[0], r_im[0], r_re[1], r_im[1]
    a2r, a2i, a3r, a3i = r_re[2], r_im[2], r_re[3], r_im[3]
    a4r, a4i, a5r, a5i = r_re[4], r_im[4], r_re[5], r_im[5]
    p0r, p0i, p1r, p1i, p2r, p2i = ph_re[0], ph_im[0], ph_re[1], ph_im[1], ph_re[2], ph_im[2]
    y0r, y0i, y1r, y1i = d_re[row], d_im[row], d_re[row + 1], d_im[row + 1]
    y2r, y2i = d_re[row + 2], d_im[row + 2]
    for t in range(np.uint64(n)):
        s0r = a0r[t] + a3r[t]
        s0i = a0i[t] + a3i[t]
        s1r = a1r[t] + a4r[t]
        s1i = a1i[t] + a4i[t]
        s2r = a2r[t] + a5r[t]
        s2i = a2i[t] + a5i[t]
        e0r = a0r[t] - a3r[t]
        e0i = a0i[t] - a3i[t]
        e1r = a1r[t] - a4r[t]
        e1i = a1i[t] - a4i[t]
        e2r = a2r[t] - a5r[t]
        e2i = a2i[t] - a5i[t]
        zr = s0r + s1r + s2r
        zi = s0i + s1i + s2i
        y0r[c + t] = zr * p0r[t] - zi * p0i[t]
        y0i[c + t] = zr * p0i[t] + zi * p0r[t]
        zr = e0r + h * (e1r - e2r) - s3 * (e1i + e2i)
        zi = e0i + h * (e1i - e2i) + s3 * (e1r + e2r)
        y1r[c + t] = zr * p1r[t] - zi * p1i[t]
        y1i[c + t] = zr * p1i[t] + zi * p1r[t]
        zr = s0r - h * (s1r + s2r) - s3 * (s1i - s2i)
        zi = s0i - h * (s1i + s2i) + s3 * (s1r - s2r)
        y2r[c + t] = zr * p2r[t] - zi * p2i[t]
        y2i[c + t] = zr * p2i[t] + zi * p2r[t]


@njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _accumulate_moments(y_re: np.ndarray, y_im: np.ndarray, lo: int, hi: int,
                        acc: np.ndarray) -> None:
    """Add the raw moments of ``y[lo:hi]`` to ``acc`` (float64).

    ``acc`` holds the sums of :math:`c`, :math:`|c|^2`, :math:`|c|^4`, :math:`|c|^2 c` and
    :math:`c^2` (real and imaginary parts): ``[Re c, Im c, |c|^2, |c|^4, Re |c|^2 c,
    Im |c|^2 c, Re c^2, Im c^2 / 2]``. Single-precision partial sums over ``_MOMENT_RUN``
    samples (vectorised, 8 or 16 lanes) are scaled back and added in double: about 1e-7
    relative, 3 times faster than double accumulation. The samples are divided by the mean
    modulus of their run first (at most ``_MOMENT_RUN`` times it after), so that fourth
    powers neither overflow nor underflow in single precision (samples up to 1e30 and more).
    """
    for j0 in range(lo, hi, _MOMENT_RUN):
        j1 = np.uint64(min(j0 + _MOMENT_RUN, hi))
        size = np.float32(0.0)
        for t in range(np.uint64(j0), j1):
            size += abs(y_re[t]) + abs(y_im[t])
        if not size > 0.0:
            continue
        inv = np.float32(min((j1 - j0) / float(size), 1e38))
        z = np.float32(0.0)
        s_a, s_b, s_p, s_pp, s_pa, s_pb, s_q, s_ab = z, z, z, z, z, z, z, z
        for t in range(np.uint64(j0), j1):
            a = y_re[t] * inv
            b = y_im[t] * inv
            p = a * a + b * b
            s_a += a
            s_b += b
            s_p += p
            s_pp += p * p
            s_pa += p * a
            s_pb += p * b
            s_q += a * a - b * b
            s_ab += a * b
        s1 = 1.0 / float(inv)
        s2 = s1 * s1
        acc[0] += s_a * s1
        acc[1] += s_b * s1
        acc[2] += s_p * s2
        acc[3] += s_pp * (s2 * s2)
        acc[4] += s_pa * (s2 * s1)
        acc[5] += s_pb * (s2 * s1)
        acc[6] += s_q * s2
        acc[7] += s_ab * s2


@njit(cache=True, nogil=True)
def _kurtosis_from_moments(acc: np.ndarray, m: int) -> float:
    r"""E|c - mu|^4 / E^2|c - mu|^2 - 2 from the sums of :func:`_accumulate_moments`.

    With :math:`\mu = E c`: :math:`E|c - \mu|^2 = E|c|^2 - |\mu|^2` and
    :math:`E|c - \mu|^4 = E|c|^4 - 4 \Re(\bar\mu E|c|^2 c) + 4 |\mu|^2 E|c|^2
    + 2 \Re(\bar\mu^2 E c^2) - 3 |\mu|^4` (expand :math:`(|c|^2 - 2 \Re(c \bar\mu) +
    |\mu|^2)^2`). The band signals have a mean much smaller than their spread, so the
    correction terms are small and nothing cancels.
    """
    if m <= 0:
        return 0.0
    mr = acc[0] / m
    mi = acc[1] / m
    e2 = acc[2] / m
    e4 = acc[3] / m
    gr = acc[4] / m
    gi = acc[5] / m
    qr = acc[6] / m
    qi = 2.0 * acc[7] / m
    mu2 = mr * mr + mi * mi
    var = e2 - mu2
    m4 = (e4 - 4.0 * (gr * mr + gi * mi) + 4.0 * mu2 * e2
          + 2.0 * (qr * (mr * mr - mi * mi) + 2.0 * qi * mr * mi) - 3.0 * mu2 * mu2)
    return m4 / (var * var) - 2.0 if var > 2.2250738585072014e-298 else 0.0


@njit(cache=True, nogil=True, fastmath=_FASTMATH)
def real_kurtosis(x: np.ndarray) -> float:
    """E x^4 / E^2 x^2 - 3 of a real float64 signal about its mean: the kurtogram's level 0.

    :func:`complex_kurtosis` in two passes without temporaries (0 without energy).
    """
    n = x.shape[0]
    s = 0.0
    for i in range(n):
        s += x[i]
    mean = s / n
    e2 = 0.0
    e4 = 0.0
    for i in range(n):
        d = x[i] - mean
        p = d * d
        e2 += p
        e4 += p * p
    e2 /= n
    e4 /= n
    return e4 / (e2 * e2) - 3.0 if e2 > 2.2250738585072014e-298 else 0.0


@njit(cache=True, nogil=True, fastmath=_FASTMATH)
def bank_kernel(x_re: np.ndarray, x_im: np.ndarray, real: bool, step: int,
                 tap_w: np.ndarray, tap_off: np.ndarray, tap_n: np.ndarray,
                 tap_p: np.ndarray, pad: int, demod_re: np.ndarray, demod_im: np.ndarray,
                 phase_re: np.ndarray, phase_im: np.ndarray, start: int, store: bool,
                 out_re: np.ndarray, out_im: np.ndarray, kurt: np.ndarray) -> None:
    """Modulated polyphase bank (see :class:`_Bank`) on every row, with the band kurtosis.

    ``out[n_filters * r + f, i]`` is filter ``f`` of row ``r`` at output ``i`` (written only
    when ``store``); ``kurt[n_filters * r + f]`` is the kurtosis of its outputs ``start:``.
    Per row: demodulate and split into polyphase components once, then per block of
    ``_BLOCK`` outputs the ``P`` partial sums, the channels and their moments, all in cache.
    """
    n_nodes, n_in = x_re.shape
    n_out = n_in // step
    n_part = tap_w.shape[0]
    n_filters = phase_re.shape[0]
    u_re = np.empty((step, pad + n_out), dtype=np.float32)
    u_im = np.empty((step, pad + n_out), dtype=np.float32)
    r_re = np.empty((n_part, _BLOCK), dtype=np.float32)
    r_im = np.empty((n_part, _BLOCK), dtype=np.float32)
    y_re = np.empty((n_filters, _BLOCK), dtype=np.float32)
    y_im = np.empty((n_filters, _BLOCK), dtype=np.float32)
    acc = np.empty((n_filters, 8))
    for node in range(n_nodes):
        _demodulate_split(x_re[node], x_im[node], real, step, pad, demod_re, demod_im,
                          u_re, u_im)
        acc[:] = 0.0
        for i0 in range(0, n_out, _BLOCK):
            n = min(_BLOCK, n_out - i0)
            for s in range(n_part):
                p = tap_p[s]
                _partial_sum(u_re[p], u_im[p], tap_w[s], tap_off[s], tap_n[s], i0, n,
                             r_re[s], r_im[s])
            if store:
                d_re, d_im, row, col = out_re, out_im, n_filters * node, i0
            else:
                d_re, d_im, row, col = y_re, y_im, 0, 0
            if n_part == 4:
                _combine2(r_re, r_im, phase_re, phase_im, d_re, d_im, row, col, n)
            else:
                _combine3(r_re, r_im, phase_re, phase_im, d_re, d_im, row, col, n)
            lo = max(start - i0, 0)
            if lo < n:
                for f in range(n_filters):
                    _accumulate_moments(d_re[row + f], d_im[row + f], col + lo, col + n,
                                        acc[f])
        for f in range(n_filters):
            kurt[n_filters * node + f] = _kurtosis_from_moments(acc[f], n_out - start)
