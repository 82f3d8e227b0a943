"""Compiled inner loop of the native VMD (private; see :mod:`gear_diag_node.dsp.vmd`).

The loop is the ADMM scheme of Dragomiretskiy & Zosso (2014) written the way the reference codes
(Zosso's MATLAB ``VMD.m`` and vmdpy 0.2) compute it: the same Gauss-Seidel order over the modes,
the same running accumulator ``sum_uk`` (``sum_uk += u[k-1] - u[k]``), the same Wiener filter,
centroid and absolute stopping test. It differs in how, not what:

- only the non-negative half of the spectrum is stored: the references zero the negative half of
  ``f_hat_plus`` and start from zero modes, so their negative-frequency bins stay exactly zero and
  contribute nothing to any sum;
- the mirrored signal is half-sample symmetric, so its spectrum is ``phase_j * a_j`` with a
  known unit phase ``phase_j`` and a real amplitude ``a_j`` (a DCT-II). Every update multiplies
  spectra by real factors and adds them, so all of them (modes, accumulator, multiplier) keep
  that phase: the kernel works on the real amplitudes, half the data and half the arithmetic of
  the complex loop, with the same operations in the same order (:mod:`~gear_diag_node.dsp.vmd`
  rotates in and out);
- every update of a sweep is element-wise in frequency except the centroids, which are read only
  in the next sweep, so the bins are processed in blocks, all K modes per block, with the three
  reductions (mode energy, first spectral moment, squared change) accumulated on the way; up to
  four consecutive modes are updated in one pass over a block, the accumulator in a register and
  their four Wiener factors from one division;
- the bin loops are written so that LLVM vectorises them.

Every array is allocated by the caller (so ``tracemalloc`` accounts for it, and nothing keeps
per-iteration history); the kernel allocates only two length-K scratch vectors.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# Machine epsilon, the seed of the reference's ``uDiff = eps + ...`` sum.
_EPS = float(np.finfo(np.float64).eps)


# Bins processed for all K modes before moving on to the next block: the block's slices of the
# K mode amplitudes and work vectors stay in L2 cache between the passes over it.
_BLOCK = 2048

# Reassociation lets LLVM vectorise the three reductions (several partial sums instead of one
# serial chain); 'contract' allows fused multiply-adds. Both change results only at rounding
# level. No 'nnan'/'ninf': inputs are finite, but the compiler must not assume it.
_FASTMATH = {'reassoc', 'contract', 'arcp', 'nsz'}

# Bound on the Wiener denominators for the fused updates, which multiply up to four of them:
# (1e75)^4 = 1e300 stays below the float64 maximum (1.8e308). Exceeded only for alpha > ~1e75.
_Q_MAX_FUSED = 1e75


@njit(cache=True, nogil=True, fastmath=_FASTMATH, error_model='numpy')
def _update_mode_block(
    prev: np.ndarray,
    mode: np.ndarray,
    s: np.ndarray,
    g: np.ndarray,
    b0: int,
    b1: int,
    omega_k: float,
    alpha: float,
    inv_t: float,
) -> tuple[float, float, float]:
    """Wiener-filter update of one mode on bins ``b0 .. b1-1``; returns the three partial sums.

    ``prev`` is the mode swapped into the accumulator ``s``, ``g = f_hat - lambda/2`` (all real
    amplitudes). Separate 1-D arrays and unsigned indices (no negative-index wrap-around) are what
    let LLVM vectorise this loop; with 2-D indexing or signed indices it stays scalar.
    """
    diff = 0.0
    num = 0.0
    den = 0.0
    for j in range(np.uint64(b0), np.uint64(b1)):
        sj = prev[j] + s[j] - mode[j]
        s[j] = sj
        fj = j * inv_t
        dfk = fj - omega_k
        r = 1.0 / (1.0 + alpha * dfk * dfk)
        new = (g[j] - sj) * r
        d = new - mode[j]
        mode[j] = new
        diff += d * d
        p = new * new
        num += fj * p
        den += p
    return diff, num, den


@njit(cache=True, nogil=True, fastmath=_FASTMATH, error_model='numpy')
def _update_4_modes_block(
    prev: np.ndarray,
    u0: np.ndarray,
    u1: np.ndarray,
    u2: np.ndarray,
    u3: np.ndarray,
    s: np.ndarray,
    g: np.ndarray,
    b0: int,
    b1: int,
    omega: np.ndarray,
    k0: int,
    alpha: float,
    inv_t: float,
    num: np.ndarray,
    den: np.ndarray,
) -> float:
    """Gauss-Seidel updates of four consecutive modes ``k0 .. k0+3`` on bins ``b0 .. b1-1``.

    The arithmetic of :func:`_update_mode_block` for each mode in turn, in one pass over the
    bins: the accumulator stays in a register between the updates, and the Wiener factors
    ``1 / q_k``, ``q_k = 1 + alpha (f_j - omega_k)^2``, share one division
    (``1 / q_0 = q_1 (1 / (q_0 q_1 q_2 q_3)) q_2 q_3`` and so on; a few ulp from the quotient,
    and the division is the costliest instruction of the loop). The caller guarantees that the
    product of the q's cannot overflow. Adds the modes' first moments and energies to
    ``num[k0:]``, ``den[k0:]`` and returns their squared change.
    """
    w0 = omega[k0 + 0]
    w1 = omega[k0 + 1]
    w2 = omega[k0 + 2]
    w3 = omega[k0 + 3]
    n0 = 0.0
    d0 = 0.0
    n1 = 0.0
    d1 = 0.0
    n2 = 0.0
    d2 = 0.0
    n3 = 0.0
    d3 = 0.0
    diff = 0.0
    for j in range(np.uint64(b0), np.uint64(b1)):
        fj = j * inv_t
        e0 = fj - w0
        q0 = 1.0 + alpha * e0 * e0
        e1 = fj - w1
        q1 = 1.0 + alpha * e1 * e1
        e2 = fj - w2
        q2 = 1.0 + alpha * e2 * e2
        e3 = fj - w3
        q3 = 1.0 + alpha * e3 * e3
        p01 = q0 * q1
        p23 = q2 * q3
        inv = 1.0 / (p01 * p23)
        t01 = p23 * inv
        t23 = p01 * inv
        r0 = q1 * t01
        r1 = q0 * t01
        r2 = q3 * t23
        r3 = q2 * t23
        gj = g[j]
        pj = prev[j]
        sj = s[j]
        mk = u0[j]
        sj = pj + sj - mk
        pj = (gj - sj) * r0
        u0[j] = pj
        d = pj - mk
        diff += d * d
        p = pj * pj
        n0 += fj * p
        d0 += p
        mk = u1[j]
        sj = pj + sj - mk
        pj = (gj - sj) * r1
        u1[j] = pj
        d = pj - mk
        diff += d * d
        p = pj * pj
        n1 += fj * p
        d1 += p
        mk = u2[j]
        sj = pj + sj - mk
        pj = (gj - sj) * r2
        u2[j] = pj
        d = pj - mk
        diff += d * d
        p = pj * pj
        n2 += fj * p
        d2 += p
        mk = u3[j]
        sj = pj + sj - mk
        pj = (gj - sj) * r3
        u3[j] = pj
        d = pj - mk
        diff += d * d
        p = pj * pj
        n3 += fj * p
        d3 += p
        s[j] = sj
    num[k0 + 0] += n0
    den[k0 + 0] += d0
    num[k0 + 1] += n1
    den[k0 + 1] += d1
    num[k0 + 2] += n2
    den[k0 + 2] += d2
    num[k0 + 3] += n3
    den[k0 + 3] += d3
    return diff


@njit(cache=True, nogil=True, fastmath=_FASTMATH, error_model='numpy')
def _update_3_modes_block(
    prev: np.ndarray,
    u0: np.ndarray,
    u1: np.ndarray,
    u2: np.ndarray,
    s: np.ndarray,
    g: np.ndarray,
    b0: int,
    b1: int,
    omega: np.ndarray,
    k0: int,
    alpha: float,
    inv_t: float,
    num: np.ndarray,
    den: np.ndarray,
) -> float:
    """:func:`_update_4_modes_block` for 3 modes ``k0 .. k0+2``."""
    w0 = omega[k0 + 0]
    w1 = omega[k0 + 1]
    w2 = omega[k0 + 2]
    n0 = 0.0
    d0 = 0.0
    n1 = 0.0
    d1 = 0.0
    n2 = 0.0
    d2 = 0.0
    diff = 0.0
    for j in range(np.uint64(b0), np.uint64(b1)):
        fj = j * inv_t
        e0 = fj - w0
        q0 = 1.0 + alpha * e0 * e0
        e1 = fj - w1
        q1 = 1.0 + alpha * e1 * e1
        e2 = fj - w2
        q2 = 1.0 + alpha * e2 * e2
        p01 = q0 * q1
        inv = 1.0 / (p01 * q2)
        t01 = q2 * inv
        r0 = q1 * t01
        r1 = q0 * t01
        r2 = p01 * inv
        gj = g[j]
        pj = prev[j]
        sj = s[j]
        mk = u0[j]
        sj = pj + sj - mk
        pj = (gj - sj) * r0
        u0[j] = pj
        d = pj - mk
        diff += d * d
        p = pj * pj
        n0 += fj * p
        d0 += p
        mk = u1[j]
        sj = pj + sj - mk
        pj = (gj - sj) * r1
        u1[j] = pj
        d = pj - mk
        diff += d * d
        p = pj * pj
        n1 += fj * p
        d1 += p
        mk = u2[j]
        sj = pj + sj - mk
        pj = (gj - sj) * r2
        u2[j] = pj
        d = pj - mk
        diff += d * d
        p = pj * pj
        n2 += fj * p
        d2 += p
        s[j] = sj
    num[k0 + 0] += n0
    den[k0 + 0] += d0
    num[k0 + 1] += n1
    den[k0 + 1] += d1
    num[k0 + 2] += n2
    den[k0 + 2] += d2
    return diff


@njit(cache=True, nogil=True, fastmath=_FASTMATH, error_model='numpy')
def _update_2_modes_block(
    prev: np.ndarray,
    u0: np.ndarray,
    u1: np.ndarray,
    s: np.ndarray,
    g: np.ndarray,
    b0: int,
    b1: int,
    omega: np.ndarray,
    k0: int,
    alpha: float,
    inv_t: float,
    num: np.ndarray,
    den: np.ndarray,
) -> float:
    """:func:`_update_4_modes_block` for 2 modes ``k0 .. k0+1``."""
    w0 = omega[k0 + 0]
    w1 = omega[k0 + 1]
    n0 = 0.0
    d0 = 0.0
    n1 = 0.0
    d1 = 0.0
    diff = 0.0
    for j in range(np.uint64(b0), np.uint64(b1)):
        fj = j * inv_t
        e0 = fj - w0
        q0 = 1.0 + alpha * e0 * e0
        e1 = fj - w1
        q1 = 1.0 + alpha * e1 * e1
        inv = 1.0 / (q0 * q1)
        r0 = q1 * inv
        r1 = q0 * inv
        gj = g[j]
        pj = prev[j]
        sj = s[j]
        mk = u0[j]
        sj = pj + sj - mk
        pj = (gj - sj) * r0
        u0[j] = pj
        d = pj - mk
        diff += d * d
        p = pj * pj
        n0 += fj * p
        d0 += p
        mk = u1[j]
        sj = pj + sj - mk
        pj = (gj - sj) * r1
        u1[j] = pj
        d = pj - mk
        diff += d * d
        p = pj * pj
        n1 += fj * p
        d1 += p
        s[j] = sj
    num[k0 + 0] += n0
    den[k0 + 0] += d0
    num[k0 + 1] += n1
    den[k0 + 1] += d1
    return diff


@njit(cache=True, nogil=True, fastmath=_FASTMATH, error_model='numpy')
def admm_sweeps(
    f: np.ndarray,
    g: np.ndarray,
    u: np.ndarray,
    s: np.ndarray,
    lam: np.ndarray,
    omega: np.ndarray,
    alpha: float,
    tau: float,
    dc: bool,
    tol: float,
    max_iter: int,
    inv_t: float,
    group: int = 4,
) -> tuple[int, float]:
    """Run VMD sweeps in place until ``u_diff <= tol`` or ``max_iter`` sweeps.

    All spectra are real amplitudes: the spectrum on bin j is ``phase_j`` times the value here,
    with the same unit ``phase_j`` for every array (see the module docstring).

    Parameters
    ----------
    f : float64 (M,)
        Non-negative half (bins ``0 .. M-1`` of a length ``T = 2M`` DFT) of the mirrored signal.
    g : float64 (M,)
        Work vector, in place: must enter as ``f_hat - lambda/2`` and is kept so.
    u : float64 (K, M)
        Mode spectra on the same bins, updated in place.
    s : float64 (M,)
        Running Gauss-Seidel accumulator ``sum_uk``, in place. Before the first sweep it must hold
        the sum of modes ``0 .. K-2`` so that the first update of mode 0 sees the sum of the
        others (zero for a cold start, exactly as the references' scalar ``sum_uk = 0``).
    lam : float64 (M,)
        Dual variable (Lagrange multiplier spectrum), in place; untouched when ``tau == 0``.
    omega : float64 (K,)
        Centre frequencies in cycles/sample, in place.
    alpha, tau : float
        Bandwidth penalty and dual-ascent step.
    dc : bool
        Hold ``omega[0]`` at zero.
    tol : float
        Stop when ``u_diff = eps + (1/T) sum_k ||u_k^{n+1} - u_k^n||^2 <= tol`` (the references'
        absolute criterion; not the relative one printed in the paper).
    max_iter : int
        Maximum number of sweeps.
    inv_t : float
        ``1/T``: the bin spacing in cycles/sample and the weight of the convergence sum.
    group : int
        Modes updated together in one pass over a block of bins, 1 .. 4 (default 4). 1 is the
        per-mode loop with one division per bin and mode; 2 .. 4 fuse the updates (same
        Gauss-Seidel order, Wiener factors a few ulp apart). A sweep whose Wiener denominators
        could overflow a product of four uses 1.

    Returns
    -------
    n_iter : int
        Sweeps performed.
    u_diff : float
        The convergence measure after the last sweep.
    """
    k_modes, m_bins = u.shape
    num = np.empty(k_modes)
    den = np.empty(k_modes)
    n_iter = 0
    u_diff = tol + _EPS
    use_dual = tau != 0.0
    while n_iter < max_iter:
        num[:] = 0.0
        den[:] = 0.0
        diff = 0.0
        # Largest Wiener denominator q = 1 + alpha (f - omega_k)^2 over the bins f in [0, 1/2).
        e_max = 0.0
        for k in range(k_modes):
            e_max = max(e_max, abs(omega[k]), abs(0.5 - omega[k]))
        fuse = group if 1.0 + alpha * e_max * e_max <= _Q_MAX_FUSED else 1
        for b0 in range(0, m_bins, _BLOCK):
            b1 = min(b0 + _BLOCK, m_bins)
            k = 0
            while k < k_modes:
                # Mode 0 swaps the last mode (newest, from the previous sweep) in and itself out;
                # mode k > 0 swaps mode k-1 (just updated) in and itself out.
                kp = k_modes - 1 if k == 0 else k - 1
                n_fused = max(1, min(fuse, k_modes - k))
                if n_fused == 4:
                    diff += _update_4_modes_block(
                        u[kp], u[k], u[k + 1], u[k + 2], u[k + 3], s, g,
                        b0, b1, omega, k, alpha, inv_t, num, den,
                    )  # fmt: skip
                elif n_fused == 3:
                    diff += _update_3_modes_block(
                        u[kp], u[k], u[k + 1], u[k + 2], s, g,
                        b0, b1, omega, k, alpha, inv_t, num, den,
                    )  # fmt: skip
                elif n_fused == 2:
                    diff += _update_2_modes_block(
                        u[kp], u[k], u[k + 1], s, g, b0, b1, omega, k, alpha, inv_t, num, den,
                    )  # fmt: skip
                else:
                    d, nk, dk = _update_mode_block(
                        u[kp], u[k], s, g, b0, b1, omega[k], alpha, inv_t,
                    )  # fmt: skip
                    diff += d
                    num[k] += nk
                    den[k] += dk
                k += n_fused
        if use_dual:
            for j in range(m_bins):
                t = 0.0
                for k in range(k_modes):
                    t += u[k, j]
                lam[j] += tau * (t - f[j])
                g[j] = f[j] - 0.5 * lam[j]
        for k in range(k_modes):
            if dc and k == 0:
                continue
            # A mode with no energy (e.g. an all-zero signal) keeps its frequency instead of
            # becoming 0/0 = NaN as in the references.
            if den[k] > 0.0:
                omega[k] = num[k] / den[k]
        n_iter += 1
        u_diff = abs(_EPS + inv_t * diff)
        if u_diff <= tol:
            break
    return n_iter, u_diff


@njit(cache=True, nogil=True, fastmath=_FASTMATH, error_model='numpy')
def fixed_point_modes(
    f: np.ndarray,
    omega: np.ndarray,
    alpha: float,
    inv_t: float,
    u: np.ndarray,
) -> None:
    """Mode spectra at the fixed point of the tau = 0 mode update for fixed ``omega``, in place.

    Per bin j at frequency ``j / T``: ``u_k = f g_k / (1 + sum_i g_i)`` with
    ``g_k = 1 / (alpha (j / T - omega_k)^2)`` (``1e300`` at ``omega_k`` itself, so that bin
    goes to mode k). Real amplitudes, like :func:`admm_sweeps`. See
    :func:`gear_diag_node.dsp.vmd.vmd`, Notes.
    """
    k_modes, m_bins = u.shape
    gk_all = np.empty(k_modes)
    for j in range(m_bins):
        fj = j * inv_t
        total = 1.0
        for k in range(k_modes):
            d = fj - omega[k]
            gk = 1.0 / max(alpha * d * d, 1e-300)
            gk_all[k] = gk
            total += gk
        inv = 1.0 / total
        for k in range(k_modes):
            u[k, j] = gk_all[k] * inv * f[j]


# Bins per block of the fixed-point map: its 2 K + 2 rows of scratch stay in L1/L2 cache.
_FP_BLOCK = 1024


@njit(cache=True, nogil=True, fastmath=_FASTMATH, error_model='numpy')
def fixed_point_map(
    power: np.ndarray,
    freq: np.ndarray,
    omega: np.ndarray,
    alpha: float,
    dc: bool,
    out: np.ndarray,
    work: np.ndarray,
) -> float:
    """One majorise-minimise step of the reduced VMD problem; returns its objective at ``omega``.

    For tau = 0 and fixed centre frequencies the mode update has the closed-form fixed point
    ``u_k = f g_k / (1 + S)``, ``g_k = 1 / a_k``, ``a_k = alpha (nu_j - omega_k)^2``,
    ``S = sum_k g_k`` on bin j at frequency ``nu_j`` (see :func:`fixed_point_modes`). This kernel
    evaluates, in one pass over the bins, the centroids of those modes,
    ``out_k = sum_j nu_j u_k^2 / sum_j u_k^2`` (what the next ADMM sweep would set ``omega_k``
    to; ``omega_0`` is kept when ``dc``), and the reduced objective
    ``Phi(omega) = sum_j f_j^2 / (1 + S_j)``, the VMD functional
    ``sum_j (f - sum_k u_k)^2 + sum_k a_k u_k^2`` minimised over the modes. ``Phi`` does not
    increase from ``omega`` to ``out`` (the centroids minimise the functional for fixed modes),
    and the fixed points of the map are the stationary points of ``Phi``.

    Both depend on the spectrum only through its power ``f_j^2``, so the bins are given as
    ``power`` (``f_j^2``) and ``freq`` (``nu_j = j / T``): the same kernel runs on a coarser
    grid of aggregated bins (power sums at their power-weighted mean frequencies).

    ``u_k^2 = f^2 P_k^2 / (P + sum_i P_i)^2`` with ``P = prod_i a_i`` and
    ``P_k = prod_{i != k} a_i``: one division per bin instead of K + 1 (the division dominates
    the loop), and the bin at ``omega_k`` itself (``a_k = 0``) goes to mode k without a special
    case. The caller guarantees that the products cannot overflow (``K log10(alpha / 4) < 250``).

    ``work`` is float64 (2 K + 2, ``_FP_BLOCK``) scratch. Every loop runs over one row (a 1-D
    array) with an unsigned index, so LLVM vectorises it.
    """
    k_modes = omega.shape[0]
    m_bins = power.shape[0]
    num = np.zeros(k_modes)
    den = np.zeros(k_modes)
    phi = 0.0
    acc = work[2 * k_modes]  # running prefix, then suffix product, then p / (P + sum P_k)^2
    tot = work[2 * k_modes + 1]  # P + sum_k P_k
    for b0 in range(0, m_bins, _FP_BLOCK):
        nb = min(_FP_BLOCK, m_bins - b0)
        fr = freq[b0:b0 + nb]
        pw = power[b0:b0 + nb]
        for jj in range(np.uint64(0), np.uint64(nb)):
            acc[jj] = 1.0
        for k in range(k_modes):
            a = work[k]
            pk = work[k_modes + k]
            w = omega[k]
            for jj in range(np.uint64(0), np.uint64(nb)):
                d = fr[jj] - w
                ak = alpha * d * d
                a[jj] = ak
                pk[jj] = acc[jj]  # prod_{i < k} a_i
                acc[jj] *= ak
        for jj in range(np.uint64(0), np.uint64(nb)):
            tot[jj] = acc[jj]  # P
            acc[jj] = 1.0
        for k in range(k_modes - 1, -1, -1):
            a = work[k]
            pk = work[k_modes + k]
            for jj in range(np.uint64(0), np.uint64(nb)):
                p = pk[jj] * acc[jj]  # prod_{i != k} a_i
                pk[jj] = p
                tot[jj] += p
                acc[jj] *= a[jj]
        # The suffix loop left acc = P again.
        for jj in range(np.uint64(0), np.uint64(nb)):
            # tot = 0 only where two centres sit exactly on this bin (e.g. init=0 at bin 0
            # before any sweep): the bin's share is undefined, and it is left out.
            t = tot[jj] if tot[jj] > 0.0 else np.inf
            c = pw[jj] / t
            phi += c * acc[jj]  # f^2 / (1 + S) = f^2 P / (P + sum_k P_k)
            acc[jj] = c / t
        for k in range(k_modes):
            pk = work[k_modes + k]
            nk = 0.0
            dk = 0.0
            for jj in range(np.uint64(0), np.uint64(nb)):
                q = pk[jj]
                e = q * q * acc[jj]  # u_k^2
                nk += fr[jj] * e
                dk += e
            num[k] += nk
            den[k] += dk
    for k in range(k_modes):
        if dc and k == 0:
            out[k] = omega[k]
        elif den[k] > 0.0:
            out[k] = num[k] / den[k]
        else:
            out[k] = omega[k]
    return phi


@njit(cache=True, nogil=True, error_model='numpy')
def anderson_fixed_point(
    power: np.ndarray,
    freq: np.ndarray,
    omega: np.ndarray,
    alpha: float,
    dc: bool,
    tol: float,
    max_evals: int,
    max_step: float,
    hist_dx: np.ndarray,
    hist_dr: np.ndarray,
    n_hist: int,
) -> tuple[int, bool, int]:
    """Solve ``omega = G(omega)`` (:func:`fixed_point_map`) by safeguarded Anderson mixing.

    Anderson acceleration (Walker & Ni 2011, type II, mixing parameter 1): from the differences
    ``dX``, ``dR`` of the last iterates ``x_i`` and their residuals ``r_i = G(x_i) - x_i``, the
    next iterate is ``G(x) - (dX + dR) gamma`` with ``gamma`` the least-squares solution of
    ``dR gamma = r``. Safeguards keep it on the descent path of the plain map (the one the ADMM
    sweeps follow), so that it converges to the same fixed point: a candidate is used only if it
    keeps the centre frequencies in [0, 1/2], in the order of the plain step and within
    ``max_step`` (cycles/sample) of it (a trust region: an extrapolation must not carry a mode
    over to another component of the spectrum), and only if the reduced objective ``Phi`` does
    not increase; otherwise the plain step ``G(x)`` is taken (the majorise-minimise step, which
    never increases ``Phi``) and the history is kept.

    ``hist_dx``, ``hist_dr`` (depth, K) hold the last ``n_hist`` differences, oldest first, in
    and out: a run on the exact bins can start from the secant information of a run on coarse
    bins (their maps differ by a nearly constant offset, their differences hardly).

    ``omega`` is updated in place to ``G`` of the last iterate. Returns the number of
    evaluations of ``G``, whether ``max |G(x) - x| <= tol`` (cycles/sample) was reached within
    ``max_evals`` of them, and the new ``n_hist``.
    """
    k_modes = omega.shape[0]
    depth = hist_dx.shape[0]
    work = np.empty((2 * k_modes + 2, _FP_BLOCK))
    w = omega.copy()
    gw = np.empty(k_modes)
    g2 = np.empty(k_modes)
    w_prev = np.empty(k_modes)
    r_prev = np.empty(k_modes)
    phi = fixed_point_map(power, freq, w, alpha, dc, gw, work)
    n_evals = 1
    have_prev = False
    while True:
        r = gw - w
        if have_prev:
            if n_hist == depth:
                for i in range(depth - 1):
                    hist_dx[i] = hist_dx[i + 1]
                    hist_dr[i] = hist_dr[i + 1]
                n_hist = depth - 1
            hist_dx[n_hist] = w - w_prev
            hist_dr[n_hist] = r - r_prev
            n_hist += 1
        w_prev[:] = w
        r_prev[:] = r
        have_prev = True
        if np.max(np.abs(r)) <= tol:
            omega[:] = gw
            return n_evals, True, n_hist
        if n_evals >= max_evals:
            omega[:] = gw
            return n_evals, False, n_hist
        cand = gw.copy()
        accelerated = False
        if n_hist >= 1:
            d_r = np.ascontiguousarray(hist_dr[:n_hist].T)
            d_x = np.ascontiguousarray(hist_dx[:n_hist].T)
            gamma = np.linalg.lstsq(d_r, r, rcond=1e-12)[0]
            trial = gw - (d_x + d_r) @ gamma
            order = np.argsort(gw)
            ok = bool(np.all(np.isfinite(trial)))
            for i in range(k_modes):
                if not (0.0 <= trial[i] <= 0.5) or abs(trial[i] - gw[i]) > max_step:
                    ok = False
            for i in range(k_modes - 1):
                if not trial[order[i]] < trial[order[i + 1]]:
                    ok = False
            if ok:
                phi2 = fixed_point_map(power, freq, trial, alpha, dc, g2, work)
                n_evals += 1
                # Rounding slack: near the fixed point Phi changes by O(|r|^2) only.
                if phi2 <= phi + 1e-13 * abs(phi):
                    cand = trial
                    accelerated = True
        if not accelerated:
            phi2 = fixed_point_map(power, freq, cand, alpha, dc, g2, work)
            n_evals += 1
        w = cand
        phi = phi2
        gw[:] = g2
