r"""Fast Kurtogram: Antoni's 1/3-binary tree of complex band-pass filters.

The kurtogram maps the spectral kurtosis of a signal over a dyadic-and-ternary tiling of the
(frequency, bandwidth) plane. Antoni's fast algorithm (2007) builds it with a tree of
quasi-analytic filters: at each node a binary quadrature pair splits the band in two halves,
each decimated by 2, and a ternary bank splits it in three thirds, each decimated by 3. Level
``k`` of the binary tree has ``2**k`` bands of width ``fs * 2**-(k+1)``; the ternary split of a
level ``k`` node gives the intermediate level ``k + log2(3)`` with bands of width
``fs / (3 * 2**(k+1))``.

The filters follow Antoni's reference design: the binary low-pass prototype is
``fir1(16, 0.4)`` (17-tap Hamming-window FIR, cut-off 0.4 of Nyquist) modulated by
:math:`e^{j\pi n/4}` so that it passes the lower half :math:`[0, f_s/4]` of the analytic band,
its quadrature mirror passes the upper half; the ternary prototype is ``fir1(24, 0.267)``
modulated by :math:`e^{j 2\pi n/12}`, then shifted by 1/6 and 1/3 of the sample rate. After
decimation the upper-half branch is multiplied by :math:`(-1)^n`, which moves its band back to
:math:`[0, f_s/4]` of the new rate, so children stay in frequency order.

All the filters of a bank are modulations of one real symmetric prototype ``w``:
:math:`h[k] = w[k] e^{j \pi k / 4}` and :math:`g[k] = w[k] e^{j 3 \pi k / 4}` (``w`` being
symmetric, this is the mirror above), the thirds :math:`w_3[k] e^{j 2 \pi (2 f + 1) k / 12}`.
Each split is computed as a modulated (DFT) polyphase filter bank [2]_ (see :class:`_Bank`):
the node is demodulated once, the taps of ``w`` are shared out between ``P`` partial sums
(``P = 4`` binary, ``6`` ternary), real filters on complex data, and every channel is a small
DFT of the partial sums times an output phase, the same samples as filtering by each complex
filter; the band kurtosis is accumulated while the channels are written.

The kurtosis of a complex band signal :math:`c` is
:math:`E|c|^4 / (E|c|^2)^2 - 2` (zero for circular Gaussian noise); negative values are clipped
to zero, as in the reference. The raw (real) signal at level 0 uses
:math:`E x^4 / (E x^2)^2 - 3`.

References
----------
.. [1] J. Antoni, "Fast computation of the kurtogram for the detection of transient faults",
   Mechanical Systems and Signal Processing 21(1), 108-124, 2007.
.. [2] R. E. Crochiere and L. R. Rabiner, "Multirate Digital Signal Processing",
   Prentice-Hall, 1983 (DFT filter banks and their polyphase structures).

"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from gear_diag_node.dsp.errors import KurtogramError
from gear_diag_node.dsp.kernels import KERNELS
from gear_msgs_py.validation import real_signal

__all__ = [
    'KurtogramBand',
    'KurtogramResult',
    'band_signal',
    'complex_kurtosis',
    'fast_kurtogram',
    'level_for_bandwidth',
    'max_level',
]

#: The reference refuses levels above log2(N) - 7: each band then keeps at least ~128 samples.
_LEVEL_MARGIN = 7
#: Empirical standard deviation of the complex-envelope kurtosis of Gaussian noise in a band
#: with M decimated samples is about _NULL_SD_COEF / sqrt(M) (2/sqrt(M) for independent
#: samples; the analytic band signals are oversampled by 2, hence ~2*sqrt(2)).
_NULL_SD_COEF = 2.0 * math.sqrt(2.0)
#: Single precision for the tree (real and imaginary parts stored apart): twice the SIMD
#: lanes of double, and kurtosis needs only a few digits (it is accumulated in double).
_WORK_DTYPE = np.float32


@lru_cache(maxsize=1)
def _filters() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Return the binary pair (h, g) and the ternary bank (h1, h2, h3)."""
    n2 = np.arange(17)
    # fir1(16, 0.4): 17 taps, Hamming window, cut-off 0.4 of Nyquist, unit DC gain.
    h = _firwin_lowpass(17, 0.4) * np.exp(1j * np.pi * n2 / 4)
    # Quadrature mirror: time reversal moves the pass band to -fs/8, (-1)^n adds fs/2,
    # so g is centred on 3 fs / 8 and passes the upper half [fs/4, fs/2].
    g = h[::-1] * (-1.0) ** n2
    n3 = np.arange(25)
    h1 = _firwin_lowpass(25, 2.0 / 3.0 * 0.4) * np.exp(2j * np.pi * n3 / 12)
    h2 = h1 * np.exp(2j * np.pi * n3 / 6)
    h3 = h1 * np.exp(2j * np.pi * n3 / 3)
    return h, g, h1, h2, h3


def _firwin_lowpass(numtaps: int, cutoff: float) -> np.ndarray:
    """Windowed-sinc low-pass: MATLAB ``fir1(numtaps - 1, cutoff)``, ``scipy.signal.firwin``.

    Hamming window (symmetric), cut-off as a fraction of Nyquist, scaled to unit gain at
    DC; the same numbers as ``scipy.signal.firwin(numtaps, cutoff)`` to rounding (tested),
    without importing ``scipy.signal`` (about 0.5 s of start-up).
    """
    m = np.arange(numtaps) - 0.5 * (numtaps - 1)
    h = cutoff * np.sinc(cutoff * m) * np.hamming(numtaps)
    return h / h.sum()


def max_level(n_samples: int) -> int:
    """Deepest level the Fast Kurtogram allows for ``n_samples``: floor(log2(N) - 7).

    Parameters
    ----------
    n_samples : int
        Signal length.

    Returns
    -------
    int
        The largest ``nlevel`` accepted by :func:`fast_kurtogram` (0 if N < 256).

    """
    n_samples = int(n_samples)
    if n_samples < 2:
        return 0
    return max(0, math.floor(math.log2(n_samples) - _LEVEL_MARGIN))


def _level_bandwidth_hz(fs_hz: float, level):
    """Bandwidth, Hz, of the bands of (binary or intermediate) ``level``: fs / 2^(level + 1)."""
    return fs_hz * 2.0 ** -(level + 1.0)


def _wide_enough(bandwidth_hz, min_bandwidth_hz: float):
    """Whether a band (or each) is at least ``min_bandwidth_hz`` wide, to rounding."""
    return bandwidth_hz >= min_bandwidth_hz * (1 - 1e-9)


def level_for_bandwidth(nlevel: int, fs_hz: float, min_bandwidth_hz: float) -> int:
    """Shallowest ``nlevel`` whose tree holds every row at least ``min_bandwidth_hz`` wide.

    The rows of :func:`fast_kurtogram` down to binary level ``k`` do not depend on the
    levels below, and its tree with ``nlevel`` levels computes the binary levels
    ``1 .. nlevel`` and the intermediate levels ``k - 1 + log2(3)`` for ``k < nlevel``. A
    search among bands at least ``min_bandwidth_hz`` wide (:meth:`KurtogramResult.candidates`)
    therefore finds the same bands, with the same kurtosis, in the returned shallower tree;
    each level left out would have cost about as much as any level above it.

    Parameters
    ----------
    nlevel : int
        Deepest level allowed (e.g. :func:`max_level` of the signal length), >= 1.
    fs_hz : float
        Sample rate, Hz.
    min_bandwidth_hz : float
        Narrowest band searched, Hz.

    Returns
    -------
    int
        In ``1 .. nlevel``.
    """
    def wide_enough(level: float) -> bool:  # the eligibility test of candidates()
        return _wide_enough(_level_bandwidth_hz(fs_hz, level), min_bandwidth_hz)

    need = 1
    for k in range(1, int(nlevel) + 1):
        if wide_enough(float(k)):
            need = k
        if wide_enough((k - 1) + math.log2(3.0)):
            need = max(need, k + 1)  # level k's intermediate row needs k < nlevel
    return max(1, min(int(nlevel), need))


def complex_kurtosis(c: np.ndarray, *, axis: int = -1) -> np.ndarray:
    """Kurtosis of the complex envelope, E|c|^4 / E^2|c|^2 - 2, along ``axis``.

    Zero for circular complex Gaussian noise, negative for a constant-modulus signal (a
    sinusoid), large for a sparse impulsive one. Real input uses the real-signal excess
    kurtosis E x^4 / E^2 x^2 - 3. A band with no energy returns 0.

    Parameters
    ----------
    c : numpy.ndarray
        Band signal(s).
    axis : int
        Axis of time.

    Returns
    -------
    numpy.ndarray
        Kurtosis (not clipped).

    """
    c = np.asarray(c)
    c = c - c.mean(axis=axis, keepdims=True)
    p = c.real * c.real + c.imag * c.imag if np.iscomplexobj(c) else c * c
    e2 = p.mean(axis=axis, dtype=np.float64)
    e4 = (p * p).mean(axis=axis, dtype=np.float64)
    offset = 3.0 if not np.iscomplexobj(c) else 2.0
    with np.errstate(divide='ignore', invalid='ignore'):
        k = e4 / (e2 * e2) - offset
    return np.where(e2 > np.finfo(float).tiny * 1e10, k, 0.0)


@dataclass(frozen=True, eq=False)
class KurtogramResult:
    """Fast Kurtogram of one signal.

    Attributes
    ----------
    kurtogram : numpy.ndarray
        ``(2 * nlevel, 3 * 2**nlevel)`` spectral kurtosis (clipped at 0). Row ``r`` is the
        level ``levels[r]``; each band is repeated over the columns it covers, so column ``j``
        spans ``[j, j + 1] * fs / (3 * 2**(nlevel + 1))``.
    levels : numpy.ndarray
        Fractional level of each row: 0, 1, 1.585, 2, 2.585, ..., nlevel.
    bandwidths_hz : numpy.ndarray
        Band width of each row, ``fs * 2**-(level + 1)`` in Hz.
    freqs_hz : numpy.ndarray
        Centre frequency of each column, Hz.
    nlevel : int
        Deepest binary level computed.
    fs_hz : float
        Sample rate, Hz.
    n_samples : int
        Length of the analysed signal.
    best_row : int
        Row of the maximum.
    best_band : int
        Index of the best band within its row (0 = lowest frequency).
    best_level : float
        Fractional level of the maximum.
    center_hz : float
        Centre frequency of the best band, Hz.
    bandwidth_hz : float
        Width of the best band, Hz.
    kurtosis : float
        Spectral kurtosis of the best band.
    null_sd : float
        Standard deviation of the band kurtosis under Gaussian noise for the best band's
        number of samples; ``kurtosis / null_sd`` is its z-score.

    """

    kurtogram: np.ndarray
    levels: np.ndarray
    bandwidths_hz: np.ndarray
    freqs_hz: np.ndarray
    nlevel: int
    fs_hz: float
    n_samples: int
    best_row: int
    best_band: int
    best_level: float
    center_hz: float
    bandwidth_hz: float
    kurtosis: float
    null_sd: float
    row_samples: np.ndarray | None = None

    @property
    def z_score(self) -> float:
        """Best kurtosis in units of its Gaussian-noise standard deviation."""
        return self.kurtosis / self.null_sd if self.null_sd > 0 else 0.0

    def candidates(self, n: int, *, min_bandwidth_hz: float = 0.0,
                   max_frequency_hz: float = math.inf) -> list[KurtogramBand]:
        """Return the ``n`` most impulsive bands that are clear of each other.

        The first is the kurtogram maximum (:attr:`center_hz`, ...) when it is eligible; each
        next one is the best band overlapping by at most a quarter of its width any earlier
        band widened by half that band's width on each side: the best bands elsewhere in
        frequency, which matter when a strong
        impulsive source other than the fault (an electrical or a structural transient)
        holds the maximum. Bands narrower than ``min_bandwidth_hz`` or reaching above
        ``max_frequency_hz`` (Hz) are not offered.
        """
        out: list[KurtogramBand] = []
        ncol = self.kurtogram.shape[1]
        rows, bands, values = [], [], []
        for row, bw in enumerate(self.bandwidths_hz):
            if not _wide_enough(bw, min_bandwidth_hz):
                continue
            n_bands = round(self.fs_hz / 2.0 / bw)
            values.append(self.kurtogram[row, :: ncol // n_bands])
            rows.append(np.full(n_bands, row))
            bands.append(np.arange(n_bands))
        if not rows:
            return out
        row_of, band_of, value_of = (np.concatenate(a) for a in (rows, bands, values))
        width_of = self.bandwidths_hz[row_of]
        center_of = (band_of + 0.5) * width_of
        # Highest kurtosis first; ties to lower frequency, then wider band (as the maximum).
        order = np.lexsort((row_of, center_of, -value_of))
        order = order[(band_of[order] + 1) * width_of[order]
                      <= max_frequency_hz * (1 + 1e-9)]
        for i in order.tolist():
            row, b, bw = int(row_of[i]), int(band_of[i]), float(width_of[i])
            lo, hi = b * bw, (b + 1) * bw
            # A source spreads into neighbouring bands: keep clear of each earlier band
            # widened by half its width on both sides.
            if any(min(hi, c.center_hz + c.bandwidth_hz) - max(lo, c.center_hz - c.bandwidth_hz)
                   > 0.25 * bw for c in out):
                continue
            m = int(self.row_samples[row]) if self.row_samples is not None else self.n_samples
            out.append(KurtogramBand(level=float(self.levels[row]), row=row, band=b,
                                     center_hz=(b + 0.5) * bw, bandwidth_hz=bw,
                                     kurtosis=float(value_of[i]),
                                     null_sd=_NULL_SD_COEF / math.sqrt(max(m, 1))))
            if len(out) >= n:
                break
        return out


@dataclass(frozen=True)
class KurtogramBand:
    """One band of the kurtogram (see :meth:`KurtogramResult.candidates`)."""

    level: float
    row: int
    band: int
    center_hz: float
    bandwidth_hz: float
    kurtosis: float
    null_sd: float

    @property
    def z_score(self) -> float:
        """Kurtosis in units of its Gaussian-noise standard deviation."""
        return self.kurtosis / self.null_sd if self.null_sd > 0 else 0.0


# Reassociation and fused multiply-adds let LLVM vectorise the tap loops (float32, 8 lanes
# with AVX2, 16 with AVX-512); results change only at rounding level (~1e-7 relative).
_FASTMATH = {'reassoc', 'contract', 'arcp', 'nsz'}
#: Outputs per block: the partial sums of a block stay in the L1 cache. A multiple of 4, the
#: period of the demodulation and output phases (theta_0 * D = pi / 2 for both banks).
_BLOCK = 512
#: Samples per single-precision partial sum of the band moments.
_MOMENT_RUN = 128


@dataclass(frozen=True, eq=False)
class _Bank:
    r"""A modulated filter bank, decomposed for the bank kernel (:mod:`._kurtogram_kernels`).

    Filter ``f`` of the bank is :math:`c_f[k] = w[k] e^{j \theta_f k}`, ``k < K``, with one real
    prototype ``w`` (Antoni's filters are such modulated low-pass prototypes [1]_) and
    :math:`\theta_f = \theta_0 + 2 \pi f / P`; each output is decimated by ``D``.
    Output ``i`` of filter ``f``, at input time :math:`n = D i + D - 1`, is

    .. math::

        y_f[i] = \sum_k c_f[k] x[n - k]
               = e^{j \theta_0 n} \sum_{r=0}^{P-1} \omega^{f r} R_r[i], \qquad
        R_r[i] = \sum_{k \equiv r \ (P)} w[k] u[n - k], \qquad
        u[m] = x[m] e^{-j \theta_0 m},

    :math:`\omega = e^{j 2 \pi / P}` (substitute :math:`x[m] = u[m] e^{j \theta_0 m}`; the
    factor :math:`e^{j 2 \pi f k / P}` depends on ``k`` only modulo ``P``). The input is
    demodulated once for the whole bank, the ``P`` partial sums :math:`R_r` are real filters on
    complex data sharing the ``K`` taps between them (2 multiply-adds per tap and output
    instead of 4 per tap, output and filter), and each channel is a length-``P`` DFT of the
    partial sums times an output phase: the modulated (DFT) polyphase filter bank of Crochiere
    and Rabiner [2]_. ``P`` is a multiple of ``D``, so all taps of :math:`R_r` read the same
    polyphase component :math:`U_p[j] = u[D j + p]`, ``p = (D - 1 - r) mod D``:
    :math:`u[n - k] = U_p[i + q_k]` with :math:`q_k = (D - 1 - k - p) / D \le 0`.

    Attributes
    ----------
    step : int
        Decimation ``D``.
    n_filters : int
        Number of channels ``F`` (2 or 3).
    tap_w, tap_off : numpy.ndarray
        ``(P, T)`` taps of each partial sum and where they read: :math:`w[k]` and
        ``pad + q_k``, padded with zero taps up to 4 per partial sum.
    tap_n : numpy.ndarray
        ``(P,)`` taps of each partial sum (at least 4).
    tap_p : numpy.ndarray
        ``(P,)`` polyphase component read by each partial sum.
    pad : int
        Zeros ahead of each polyphase component: the filter starts from rest.
    demod_re, demod_im : numpy.ndarray
        ``(D, _BLOCK)`` :math:`e^{-j \theta_0 (D t + p)}`, the demodulation of :math:`U_p[j]`
        for ``j = t`` modulo ``_BLOCK`` (its period divides 4).
    phase_re, phase_im : numpy.ndarray
        ``(F, _BLOCK)`` :math:`e^{j \theta_0 (D t + D - 1)}`, times :math:`(-1)^t` on the
        flipped channel: the output phase of output ``t`` modulo ``_BLOCK``.

    References
    ----------
    .. [1] J. Antoni, "Fast computation of the kurtogram for the detection of transient
       faults", Mechanical Systems and Signal Processing 21(1), 108-124, 2007.
    .. [2] R. E. Crochiere and L. R. Rabiner, "Multirate Digital Signal Processing",
       Prentice-Hall, 1983.

    """

    step: int
    n_filters: int
    tap_w: np.ndarray
    tap_off: np.ndarray
    tap_n: np.ndarray
    tap_p: np.ndarray
    pad: int
    demod_re: np.ndarray
    demod_im: np.ndarray
    phase_re: np.ndarray
    phase_im: np.ndarray


def _modulated_bank(w: np.ndarray, step: int, theta0: float, n_periods: int, n_filters: int,
                    flip_last: bool) -> _Bank:
    """Decompose the bank ``w[k] exp(j (theta0 + 2 pi f / n_periods) k)``, ``f < n_filters``."""
    if n_periods % step or not math.isclose(theta0 * step, math.pi / 2):
        msg = f'no polyphase decomposition for D={step}, P={n_periods}, theta0={theta0}'
        raise ValueError(msg)
    k = np.arange(w.size)
    d = step - 1 - k
    p = d % step
    q = (d - p) // step
    pad = int(-q.min())
    groups = [k[k % n_periods == r] for r in range(n_periods)]
    width = max(4, *(g.size for g in groups))
    tap_w = np.zeros((n_periods, width), dtype=_WORK_DTYPE)
    tap_off = np.full((n_periods, width), pad, dtype=np.int64)
    for r, g in enumerate(groups):
        tap_w[r, :g.size] = w[g]
        tap_off[r, :g.size] = pad + q[g]
    t = np.arange(_BLOCK)
    demod = np.exp(-1j * theta0 * (step * t + np.arange(step)[:, np.newaxis]))
    phase = np.exp(1j * theta0 * (step * t + step - 1)) * np.ones((n_filters, 1))
    if flip_last:
        phase[-1] *= (-1.0) ** t
    return _Bank(
        step=step, n_filters=n_filters, tap_w=tap_w, tap_off=tap_off,
        tap_n=np.array([max(4, g.size) for g in groups], dtype=np.int64),
        tap_p=p[np.arange(n_periods) % step].astype(np.int64), pad=pad,
        demod_re=np.ascontiguousarray(demod.real, dtype=_WORK_DTYPE),
        demod_im=np.ascontiguousarray(demod.imag, dtype=_WORK_DTYPE),
        phase_re=np.ascontiguousarray(phase.real, dtype=_WORK_DTYPE),
        phase_im=np.ascontiguousarray(phase.imag, dtype=_WORK_DTYPE))


@lru_cache(maxsize=1)
def _banks() -> tuple[_Bank, _Bank]:
    r"""The binary and the ternary bank of :func:`_filters` as modulated polyphase banks.

    Binary: :math:`h[k] = w[k] e^{j \pi k / 4}` and, ``w`` being symmetric,
    :math:`g[k] = h[16 - k] (-1)^k = w[k] e^{j 3 \pi k / 4}`: :math:`\theta_0 = \pi / 4`,
    ``P = 4``, ``D = 2``. Ternary: :math:`w_3[k] e^{j 2 \pi (2 f + 1) k / 12}`:
    :math:`\theta_0 = \pi / 6`, ``P = 6``, ``D = 3``.
    """
    return (_modulated_bank(_firwin_lowpass(17, 0.4), 2, math.pi / 4, 4, 2, flip_last=True),
            _modulated_bank(_firwin_lowpass(25, 2.0 / 3.0 * 0.4), 3, math.pi / 6, 6, 3,
                            flip_last=False))



class _Nodes:
    """Tree nodes of one level as split float32 real and imaginary rows.

    ``real`` marks the root, whose imaginary rows are zero and are not read.
    """

    __slots__ = ('im', 're', 'real')

    def __init__(self, re: np.ndarray, im: np.ndarray, real: bool = False) -> None:
        self.re = re
        self.im = im
        self.real = real

    @classmethod
    def from_signal(cls, x: np.ndarray) -> _Nodes:
        re = np.ascontiguousarray(x[np.newaxis, :], dtype=_WORK_DTYPE)
        return cls(re, np.zeros_like(re), real=True)

    def complex(self) -> np.ndarray:
        out = np.empty(self.re.shape, dtype=np.complex64)
        out.real = self.re
        out.imag = self.im
        return out


def _filter_bank(nodes: _Nodes, bank: _Bank, start: int,
                 store: bool) -> tuple[_Nodes | None, np.ndarray]:
    """Run ``bank`` on every node: children (if ``store``) and their kurtosis after ``start``.

    The children are ``lfilter(c_f, 1, node)[D-1::D]`` for each filter ``c_f`` of the bank (a
    causal filter from rest, only the kept outputs computed), row ``n_filters * i + f`` being
    filter ``f`` of node ``i``, the tree's frequency order.
    """
    n_rows = nodes.re.shape[0] * bank.n_filters
    n_out = nodes.re.shape[-1] // bank.step
    shape = (n_rows, n_out) if store else (0, 0)
    out = _Nodes(np.empty(shape, dtype=_WORK_DTYPE), np.empty(shape, dtype=_WORK_DTYPE))
    kurt = np.empty(n_rows)
    KERNELS.bank_kernel(nodes.re, nodes.im, nodes.real, bank.step, bank.tap_w, bank.tap_off,
                 bank.tap_n, bank.tap_p, bank.pad, bank.demod_re, bank.demod_im,
                 bank.phase_re, bank.phase_im, int(start), bool(store), out.re, out.im, kurt)
    return (out if store else None), kurt


def _split2(nodes: _Nodes, start: int = 0) -> tuple[_Nodes, np.ndarray]:
    """Binary split: row ``2 i`` the lower, ``2 i + 1`` the upper half of node i, decimated by 2.

    The upper half is multiplied by ``(-1)**n`` after decimation, which moves it from
    ``[-fs'/2, 0]`` back to ``[0, fs'/2]`` of the decimated rate. Also returns the kurtosis
    of each child's samples ``start:``.
    """
    return _filter_bank(nodes, _banks()[0], start, store=True)


def _split3(nodes: _Nodes, start: int = 0,
            store: bool = True) -> tuple[_Nodes | None, np.ndarray]:
    """Ternary split: row ``3 i + j`` is third ``j`` of node ``i``, decimated by 3.

    Also returns the kurtosis of each third's samples ``start:``; the thirds themselves only
    if ``store``.
    """
    return _filter_bank(nodes, _banks()[1], start, store)


def fast_kurtogram(
    signal: np.ndarray,
    fs_hz: float,
    *,
    nlevel: int | None = None,
    min_bandwidth_hz: float = 0.0,
) -> KurtogramResult:
    """Compute the Fast Kurtogram of ``signal`` and locate its maximum.

    Parameters
    ----------
    signal : numpy.ndarray
        Real 1-D signal, any unit.
    fs_hz : float
        Sample rate in Hz.
    nlevel : int, optional
        Deepest binary level; default: :func:`max_level` of the signal length.
    min_bandwidth_hz : float
        Only bands at least this wide compete for the maximum (the full kurtogram is still
        returned). Envelope analysis of a fault at ``f`` needs bands wider than a few ``f``.

    Returns
    -------
    KurtogramResult

    Raises
    ------
    KurtogramError
        If ``nlevel`` exceeds ``log2(N) - 7`` or is below 1, or the signal is not 1-D finite.

    Examples
    --------
    >>> import numpy as np
    >>> fs = 8192.0
    >>> rng = np.random.default_rng(0)
    >>> x = rng.standard_normal(8192)
    >>> x[::512] += 30.0 * rng.standard_normal(16)
    >>> fast_kurtogram(x, fs).kurtosis > 0.0
    True

    """
    x = real_signal(signal, error=KurtogramError)
    if not (fs_hz > 0 and math.isfinite(fs_hz)):
        msg = f'fs_hz={fs_hz!r} must be a positive finite number of Hz'
        raise KurtogramError(msg)
    n = x.shape[0]
    limit = max_level(n)
    if nlevel is None:
        nlevel = limit
    nlevel = int(nlevel)
    if nlevel < 1 or nlevel > limit:
        msg = (f'nlevel={nlevel} out of range: a signal of N={n} samples allows 1..{limit} '
               f'(log2(N) - 7)')
        raise KurtogramError(msg)

    x = x - x.mean()
    h, g, h1, *_ = _filters()
    skip2, skip3 = len(h) - 1, len(h1) - 1
    ncol = 3 * 2**nlevel
    nrow = 2 * nlevel
    kgram = np.zeros((nrow, ncol))
    samples = np.zeros(nrow, dtype=np.int64)
    levels = np.zeros(nrow)

    kgram[0, :] = KERNELS.real_kurtosis(x)
    samples[0] = n
    nodes = _Nodes.from_signal(x)
    for k in range(1, nlevel + 1):
        # Ternary split of the level k-1 nodes gives the intermediate level (k-1) + log2(3).
        if k < nlevel:
            row = 2 * k
            _, kt = _split3(nodes, skip3, store=False)
            kgram[row, :] = np.repeat(kt, ncol // kt.shape[0])
            samples[row] = nodes.re.shape[-1] // 3 - skip3
            levels[row] = (k - 1) + math.log2(3.0)
        nodes, kb = _split2(nodes, skip2)
        row = 2 * k - 1
        kgram[row, :] = np.repeat(kb, ncol // kb.shape[0])
        samples[row] = nodes.re.shape[-1] - skip2
        levels[row] = k
    np.clip(kgram, 0.0, None, out=kgram)

    bandwidths = _level_bandwidth_hz(fs_hz, levels)
    freqs = (np.arange(ncol) + 0.5) * fs_hz / (2.0 * ncol)
    eligible = _wide_enough(bandwidths, min_bandwidth_hz)
    if not eligible.any():
        eligible[0] = True
    masked = np.where(eligible[:, np.newaxis], kgram, -np.inf)
    # Ties go to the lowest frequency, then to the widest band (the reference's order).
    col, row = np.unravel_index(int(np.argmax(masked.T)), masked.T.shape)
    n_bands = round(fs_hz / 2.0 / bandwidths[row])
    band = int(col) * n_bands // ncol
    center = (band + 0.5) * bandwidths[row]
    return KurtogramResult(
        kurtogram=kgram,
        levels=levels,
        bandwidths_hz=bandwidths,
        freqs_hz=freqs,
        nlevel=nlevel,
        fs_hz=float(fs_hz),
        n_samples=n,
        best_row=int(row),
        best_band=band,
        best_level=float(levels[row]),
        center_hz=float(center),
        bandwidth_hz=float(bandwidths[row]),
        kurtosis=float(kgram[row, col]),
        null_sd=float(_NULL_SD_COEF / math.sqrt(max(int(samples[row]), 1))),
        row_samples=samples,
    )


def band_signal(signal: np.ndarray, level: float, band: int) -> np.ndarray:
    """Complex decimated band signal of one node of the Fast Kurtogram tree.

    Parameters
    ----------
    signal : numpy.ndarray
        Real 1-D signal.
    level : float
        Binary level ``k`` (integer) or intermediate level ``k + log2(3)``.
    band : int
        Band index within the level, 0 = lowest frequency.

    Returns
    -------
    numpy.ndarray
        Complex samples at rate ``fs * 2**-k`` (binary) or ``fs / (3 * 2**k)`` (ternary),
        filter transient removed.

    """
    x = np.asarray(signal, dtype=np.float64)
    x = x - x.mean()
    binary = abs(level - round(level)) < 1e-9
    k = round(level) if binary else round(level - math.log2(3.0))
    n_bands = 2**k if binary else 3 * 2**k
    if not 0 <= band < n_bands:
        msg = f'band={band} out of range 0..{n_bands - 1} at level {level:g}'
        raise KurtogramError(msg)
    if k < 0 or k > max_level(x.shape[0]):
        msg = f'level={level:g} out of range for N={x.shape[0]} samples'
        raise KurtogramError(msg)
    h, _, h1, *_ = _filters()
    parent = band if binary else band // 3
    node = _Nodes.from_signal(x)
    for bit in range(k - 1, -1, -1):
        children, _ = _split2(node)
        j = (parent >> bit) & 1
        node = _Nodes(children.re[j:j + 1], children.im[j:j + 1])
    if binary:
        return node.complex()[0, len(h) - 1:] if k > 0 else x
    return _split3(node)[0].complex()[band % 3, len(h1) - 1:]
