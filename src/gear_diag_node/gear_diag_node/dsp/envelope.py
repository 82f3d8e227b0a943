"""Band-pass filtering, Hilbert envelope and envelope spectrum (Section 5, steps 3-5).

The band chosen by the Fast Kurtogram is applied as a zero-phase band-pass in the frequency
domain: the one-sided spectrum is kept inside ``[f_lo, f_hi]`` with raised-cosine edges and
everything else (including negative frequencies) is zeroed. The inverse FFT of that spectrum,
doubled, is the analytic signal of the band-passed signal, so the band-pass and the Hilbert
transform cost one FFT pair; its real part is the filtered signal and its modulus the envelope.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from gear_diag_node.dsp import fft
from gear_diag_node.dsp.errors import DiagnosisError

__all__ = ['BandpassResult', 'EnvelopeSpectrum', 'band_edges', 'bandpass_analytic',
           'envelope_spectrum', 'hann']


@dataclass(frozen=True, eq=False)
class BandpassResult:
    """A band-passed signal and its envelope.

    Attributes
    ----------
    filtered : numpy.ndarray
        Band-passed signal, same unit and length as the input.
    envelope : numpy.ndarray
        Modulus of its analytic signal (Hilbert envelope), same unit.
    f_lo_hz, f_hi_hz : float
        Pass band edges in Hz (the -6 dB points of the raised-cosine edges).

    """

    filtered: np.ndarray
    envelope: np.ndarray
    f_lo_hz: float
    f_hi_hz: float


@dataclass(frozen=True, eq=False)
class EnvelopeSpectrum:
    """One-sided amplitude spectrum of an envelope.

    Attributes
    ----------
    freqs_hz : numpy.ndarray
        Frequencies, Hz, from 0 in steps of ``fs / n_fft``.
    amplitude : numpy.ndarray
        Amplitude of each line in the envelope's unit (a sinusoidal modulation of amplitude
        ``A`` in the envelope gives a line of height ``~A``), Hann window corrected.
    resolution_hz : float
        Line spacing, Hz.

    """

    freqs_hz: np.ndarray
    amplitude: np.ndarray
    resolution_hz: float

    @cached_property
    def max_line(self) -> float:
        """Largest amplitude above DC (the envelope's unit); 0 without lines."""
        return float(self.amplitude[1:].max()) if self.amplitude.shape[0] > 1 else 0.0


def bandpass_analytic(
    signal: np.ndarray,
    fs_hz: float,
    f_lo_hz: float,
    f_hi_hz: float,
    *,
    transition: float = 0.1,
) -> BandpassResult:
    """Zero-phase band-pass and Hilbert envelope in one FFT pair.

    Parameters
    ----------
    signal : numpy.ndarray
        Real 1-D signal.
    fs_hz : float
        Sample rate, Hz.
    f_lo_hz, f_hi_hz : float
        Band edges, Hz, ``0 <= f_lo < f_hi <= fs/2``.
    transition : float
        Width of each raised-cosine edge as a fraction of the band width (0 = brick wall,
        which rings).

    Returns
    -------
    BandpassResult

    Raises
    ------
    DiagnosisError
        If the band is empty or outside ``[0, fs/2]``.

    """
    x = np.asarray(signal, dtype=np.float64)
    nyq = fs_hz / 2.0
    if not (0.0 <= f_lo_hz < f_hi_hz <= nyq * (1 + 1e-12)):
        msg = (f'band [{f_lo_hz}, {f_hi_hz}] Hz is invalid: expected '
               f'0 <= f_lo_hz < f_hi_hz <= fs/2 = {nyq}')
        raise DiagnosisError(msg)
    if not 0.0 <= transition <= 1.0:
        msg = f'transition={transition} must be in [0, 1]'
        raise DiagnosisError(msg)
    n = x.shape[0]
    n_fft = fft.next_fast_len(n)
    # The real signal's spectrum on the bins 0 .. n_fft/2 (all the analytic signal keeps).
    spec = fft.rfft(x - x.mean(), n_fft)
    f = np.arange(spec.shape[0]) * fs_hz / n_fft
    gain = _raised_cosine_band(f, f_lo_hz, f_hi_hz, transition * (f_hi_hz - f_lo_hz))
    analytic_spec = np.zeros(n_fft, dtype=np.complex128)
    analytic_spec[: f.shape[0]] = spec * gain
    # Doubling the positive half gives the analytic signal; DC and Nyquist are not doubled.
    analytic_spec[1 : (n_fft + 1) // 2] *= 2.0
    analytic = fft.ifft(analytic_spec)[:n]
    return BandpassResult(
        filtered=analytic.real.copy(),
        envelope=np.abs(analytic),
        f_lo_hz=float(f_lo_hz),
        f_hi_hz=float(f_hi_hz),
    )


def _raised_cosine_band(f: np.ndarray, lo: float, hi: float, width: float) -> np.ndarray:
    """Gain 1 inside [lo + w/2, hi - w/2], 0 outside [lo - w/2, hi + w/2], cosine between.

    ``f`` ascending, Hz. Only the bins inside ``[lo - w/2, hi + w/2]`` are computed: outside
    it the gain is exactly 0.
    """
    if width <= 0.0:
        return ((f >= lo) & (f <= hi)).astype(np.float64)

    def edge(u: np.ndarray) -> np.ndarray:
        # u < -1/2 -> 0, u > 1/2 -> 1, raised cosine between: 0.5 at the nominal edge.
        v = np.clip(u + 0.5, 0.0, 1.0)
        return 0.5 - 0.5 * np.cos(np.pi * v)

    gain = np.zeros(f.shape[0])
    first = int(np.searchsorted(f, lo - width / 2.0, side='left'))
    stop = int(np.searchsorted(f, hi + width / 2.0, side='right'))
    support = f[first:stop]
    gain[first:stop] = edge((hi - support) / width)
    # A band starting at 0 Hz (level 0 of the kurtogram) has no lower edge to taper.
    if lo > 0.0:
        gain[first:stop] *= edge((support - lo) / width)
    return gain


def envelope_spectrum(
    envelope: np.ndarray, fs_hz: float, *, n_fft: int | None = None
) -> EnvelopeSpectrum:
    """Amplitude spectrum of an envelope (mean removed, Hann window, amplitude corrected).

    Parameters
    ----------
    envelope : numpy.ndarray
        Envelope samples.
    fs_hz : float
        Sample rate of the envelope, Hz.
    n_fft : int, optional
        FFT length (zero padding); default the envelope length, giving ``fs/N`` Hz lines.

    Returns
    -------
    EnvelopeSpectrum

    """
    e = np.asarray(envelope, dtype=np.float64)
    n = e.shape[0]
    if n < 8:
        msg = f'envelope has {n} samples, need at least 8'
        raise DiagnosisError(msg)
    n_fft = n if n_fft is None else max(int(n_fft), n)
    window = hann(n)
    spec = np.abs(fft.rfft((e - e.mean()) * window, n_fft))
    # Hann coherent gain is 1/2: a line of amplitude A gives A * n / 4 before this scaling.
    amplitude = spec * (2.0 / window.sum())
    freqs = np.arange(amplitude.shape[0]) * fs_hz / n_fft
    return EnvelopeSpectrum(freqs_hz=freqs, amplitude=amplitude,
                            resolution_hz=float(fs_hz / n_fft))


@lru_cache(maxsize=8)
def hann(n: int) -> np.ndarray:
    """``numpy.hanning(n)``, computed once per length and read-only.

    Every window of a stream needs the same ones (the envelope spectrum, the mesh residual,
    the speed refinement and estimate), and ``numpy.hanning`` of 65,536 points costs about
    0.8 ms (a cosine per point).
    """
    window = np.hanning(n)
    window.flags.writeable = False
    return window


def band_edges(center_hz: float, bandwidth_hz: float, fs_hz: float) -> tuple[float, float]:
    """Clip ``center +- bandwidth/2`` to ``[0, fs/2]``."""
    lo = max(0.0, center_hz - bandwidth_hz / 2.0)
    hi = min(fs_hz / 2.0, center_hz + bandwidth_hz / 2.0)
    if not math.isfinite(lo) or hi <= lo:
        msg = f'band center_hz={center_hz}, bandwidth_hz={bandwidth_hz} is empty at fs={fs_hz}'
        raise DiagnosisError(msg)
    return lo, hi
