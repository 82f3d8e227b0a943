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

The kurtosis of a complex band signal :math:`c` is
:math:`E|c|^4 / (E|c|^2)^2 - 2` (zero for circular Gaussian noise); negative values are clipped
to zero, as in the reference. The raw (real) signal at level 0 uses
:math:`E x^4 / (E x^2)^2 - 3`.

References
----------
.. [1] J. Antoni, "Fast computation of the kurtogram for the detection of transient faults",
   Mechanical Systems and Signal Processing 21(1), 108-124, 2007.

"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba import njit

from gear_diag_node.dsp.errors import KurtogramError
from gear_msgs_py.validation import real_signal

__all__ = [
    'KurtogramBand',
    'KurtogramResult',
    'band_signal',
    'complex_kurtosis',
    'fast_kurtogram',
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
        bands: list[tuple[float, int, int]] = []
        for row, bw in enumerate(self.bandwidths_hz):
            if bw < min_bandwidth_hz * (1 - 1e-9):
                continue
            n_bands = round(self.fs_hz / 2.0 / bw)
            values = self.kurtogram[row, :: ncol // n_bands]
            bands += [(float(v), row, b) for b, v in enumerate(values)]
        # Highest kurtosis first; ties to lower frequency, then wider band (as the maximum).
        bands.sort(key=lambda t: (-t[0], (t[2] + 0.5) * self.bandwidths_hz[t[1]], t[1]))
        for k, row, b in bands:
            bw = float(self.bandwidths_hz[row])
            lo, hi = b * bw, (b + 1) * bw
            if hi > max_frequency_hz * (1 + 1e-9):
                continue
            # A source spreads into neighbouring bands: keep clear of each earlier band
            # widened by half its width on both sides.
            if any(min(hi, c.center_hz + c.bandwidth_hz) - max(lo, c.center_hz - c.bandwidth_hz)
                   > 0.25 * bw for c in out):
                continue
            m = int(self.row_samples[row]) if self.row_samples is not None else self.n_samples
            out.append(KurtogramBand(level=float(self.levels[row]), row=row, band=b,
                                     center_hz=(b + 0.5) * bw, bandwidth_hz=bw, kurtosis=k,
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


# Reassociation and fused multiply-adds let LLVM vectorise the tap loops (float32, 16 lanes
# with AVX-512); results change only at rounding level (~1e-7 relative).
_FASTMATH = {'reassoc', 'contract', 'arcp', 'nsz'}


@njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _tap_madd(v_re: np.ndarray, v_im: np.ndarray, cr: float, ci: float, shift: int,
              o_re: np.ndarray, o_im: np.ndarray) -> None:
    """Accumulate ``o[i] += c * v[i - shift]`` for ``i >= shift``, complex in split parts.

    Separate 1-D arrays and unsigned indices are what let LLVM vectorise the loop.
    """
    s = np.uint64(shift)
    for i in range(s, np.uint64(o_re.shape[0])):
        vr = v_re[i - s]
        vi = v_im[i - s]
        o_re[i] += cr * vr - ci * vi
        o_im[i] += cr * vi + ci * vr


@njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _decimating_fir_kernel(x_re: np.ndarray, x_im: np.ndarray, c_re: np.ndarray,
                           c_im: np.ndarray, step: int, flip_last: bool,
                           out_re: np.ndarray, out_im: np.ndarray) -> None:
    """Polyphase decimating FIR bank on split real/imaginary rows, children interleaved.

    ``out[n_filters * r + f, i] = sum_k c[k, f] * x[r, step * i + step - 1 - k]``, samples
    before the start being zero (a causal filter from rest): exactly
    ``lfilter(c[:, f], 1, x[r])[step - 1::step]``. Each row is split into its ``step``
    polyphase components (contiguous), so that every tap is one contiguous multiply-add over
    the outputs, which LLVM vectorises; only the kept outputs are computed. With
    ``flip_last`` the last filter's output is multiplied by ``(-1)**i``.
    """
    n_nodes, n_in = x_re.shape
    n_taps, n_filters = c_re.shape
    n_out = n_in // step
    ph_re = np.empty((step, n_out), dtype=x_re.dtype)
    ph_im = np.empty((step, n_out), dtype=x_re.dtype)
    for r in range(n_nodes):
        xr = x_re[r]
        xi = x_im[r]
        for p in range(step):
            pr = ph_re[p]
            pi = ph_im[p]
            for j in range(n_out):
                pr[j] = xr[step * j + p]
                pi[j] = xi[step * j + p]
        for f in range(n_filters):
            o_re = out_re[n_filters * r + f]
            o_im = out_im[n_filters * r + f]
            o_re[:] = 0.0
            o_im[:] = 0.0
            for k in range(n_taps):
                # output i reads x[step * i + d] with d = step - 1 - k = step * q + p
                d = step - 1 - k
                p = d % step
                q = (d - p) // step  # <= 0
                cr = c_re[k, f]
                ci = c_im[k, f]
                _tap_madd(ph_re[p], ph_im[p], cr, ci, -q, o_re, o_im)
            if flip_last and f == n_filters - 1:
                for i in range(1, n_out, 2):
                    o_re[i] = -o_re[i]
                    o_im[i] = -o_im[i]


@njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _row_kurtosis_kernel(x_re: np.ndarray, x_im: np.ndarray, start: int,
                         out: np.ndarray) -> None:
    """E|c|^4 / E^2|c|^2 - 2 of every row's samples ``start:`` (mean removed), in float64."""
    n_rows, n = x_re.shape
    m = n - start
    for r in range(n_rows):
        xr = x_re[r]
        xi = x_im[r]
        sr = 0.0
        si = 0.0
        for j in range(start, n):
            sr += xr[j]
            si += xi[j]
        mr = sr / m
        mi = si / m
        e2 = 0.0
        e4 = 0.0
        for j in range(start, n):
            a = xr[j] - mr
            b = xi[j] - mi
            pw = a * a + b * b
            e2 += pw
            e4 += pw * pw
        e2 /= m
        e4 /= m
        out[r] = e4 / (e2 * e2) - 2.0 if e2 > 2.2250738585072014e-298 else 0.0


class _Nodes:
    """Tree nodes of one level as split float32 real and imaginary rows."""

    __slots__ = ('im', 're')

    def __init__(self, re: np.ndarray, im: np.ndarray) -> None:
        self.re = re
        self.im = im

    @classmethod
    def from_signal(cls, x: np.ndarray) -> _Nodes:
        re = np.ascontiguousarray(x[np.newaxis, :], dtype=_WORK_DTYPE)
        return cls(re, np.zeros_like(re))

    def complex(self) -> np.ndarray:
        out = np.empty(self.re.shape, dtype=np.complex64)
        out.real = self.re
        out.imag = self.im
        return out

    def kurtosis(self, start: int) -> np.ndarray:
        out = np.empty(self.re.shape[0])
        _row_kurtosis_kernel(self.re, self.im, int(start), out)
        return out


def _decimating_fir(nodes: _Nodes, taps: np.ndarray, step: int,
                    flip_last: bool = False) -> _Nodes:
    """Causal FIR filtering of every row, keeping outputs ``step-1, 2*step-1, ...``.

    Same samples as ``lfilter(tap, 1, nodes)[:, step-1::step]`` for every column ``tap`` of
    ``taps`` (a polyphase decimator: only the kept outputs are computed), children
    interleaved so that row ``n_filters * i + f`` is filter ``f`` of node ``i``, the tree's
    frequency order.
    """
    n_filters = taps.shape[1]
    shape = (nodes.re.shape[0] * n_filters, nodes.re.shape[-1] // step)
    out = _Nodes(np.empty(shape, dtype=_WORK_DTYPE), np.empty(shape, dtype=_WORK_DTYPE))
    _decimating_fir_kernel(nodes.re, nodes.im,
                           np.ascontiguousarray(taps.real, dtype=_WORK_DTYPE),
                           np.ascontiguousarray(taps.imag, dtype=_WORK_DTYPE),
                           int(step), bool(flip_last), out.re, out.im)
    return out


def _split2(nodes: _Nodes) -> _Nodes:
    """Binary split: row ``2 i`` the lower, ``2 i + 1`` the upper half of node i, decimated by 2.

    The upper half is multiplied by ``(-1)**n`` after decimation, which moves it from
    ``[-fs'/2, 0]`` back to ``[0, fs'/2]`` of the decimated rate.
    """
    h, g, *_ = _filters()
    return _decimating_fir(nodes, np.stack([h, g], axis=1), 2, flip_last=True)


def _split3(nodes: _Nodes) -> _Nodes:
    """Ternary split: row ``3 i + j`` is third ``j`` of node ``i``, decimated by 3."""
    _, _, h1, h2, h3 = _filters()
    return _decimating_fir(nodes, np.stack([h1, h2, h3], axis=1), 3)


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

    kgram[0, :] = complex_kurtosis(x)
    samples[0] = n
    nodes = _Nodes.from_signal(x)
    for k in range(1, nlevel + 1):
        # Ternary split of the level k-1 nodes gives the intermediate level (k-1) + log2(3).
        if k < nlevel:
            row = 2 * k
            t = _split3(nodes)
            kt = t.kurtosis(skip3)
            kgram[row, :] = np.repeat(kt, ncol // kt.shape[0])
            samples[row] = t.re.shape[-1] - skip3
            levels[row] = (k - 1) + math.log2(3.0)
        nodes = _split2(nodes)
        row = 2 * k - 1
        kb = nodes.kurtosis(skip2)
        kgram[row, :] = np.repeat(kb, ncol // kb.shape[0])
        samples[row] = nodes.re.shape[-1] - skip2
        levels[row] = k
    np.clip(kgram, 0.0, None, out=kgram)

    bandwidths = fs_hz * 2.0 ** -(levels + 1.0)
    freqs = (np.arange(ncol) + 0.5) * fs_hz / (2.0 * ncol)
    eligible = bandwidths >= min_bandwidth_hz * (1 - 1e-9)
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
        children = _split2(node)
        j = (parent >> bit) & 1
        node = _Nodes(children.re[j:j + 1], children.im[j:j + 1])
    if binary:
        return node.complex()[0, len(h) - 1:] if k > 0 else x
    return _split3(node).complex()[band % 3, len(h1) - 1:]
