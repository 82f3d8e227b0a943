r"""Removal of the deterministic part: shaft-synchronous residual and cepstral prewhitening.

Bearing faults give *second-order cyclostationary* signals: impulses whose spacing jitters by
the rolling elements' slip, so their spectrum is smeared rather than a comb of lines. Gears and
shafts give *deterministic* signals, discrete lines at harmonics of the shaft rates, usually
much stronger. The established bearing chain (Randall & Antoni 2011 [1]_, Sec. 3; Smith &
Randall 2015 [2]_, Sec. 3) first removes the deterministic part, then looks for impulsive
bands in what is left:

* :func:`synchronous_residual`: with the speed known, the part periodic at each shaft rate
  (all its harmonics, i.e. the time-synchronous average of that shaft, expressed in the
  frequency domain) is estimated and subtracted, as in the "TSA residual" of [2]_. It uses the
  Hann-weighted harmonic projection of :func:`~gear_diag_node.dsp.residual.mesh_residual`
  with the shaft rate as the fundamental. A gear tooth fault is periodic at its shaft and is
  removed too: this residual is for the bearing families only.
* :func:`cepstral_prewhiten`: cepstral prewhitening (Sawalhi & Randall 2011 [3]_; Borghesani
  et al. 2013 [4]_): setting the real cepstrum to zero at every quefrency but zero, i.e.
  dividing the spectrum by its modulus, ``x_w = IFFT(X / |X|)``. It flattens the spectrum, so
  discrete lines and the colouring of structural resonances both disappear while the phase,
  which carries the impulses' timing, is kept; a change of a resonance's gain (a sensor moved,
  a mount changed) therefore does not change the result, and no speed is needed.

References
----------
.. [1] R. B. Randall, J. Antoni, "Rolling element bearing diagnostics - A tutorial",
   Mechanical Systems and Signal Processing 25(2), 485-520, 2011.
.. [2] W. A. Smith, R. B. Randall, "Rolling element bearing diagnostics using the Case
   Western Reserve University data: A benchmark study", Mechanical Systems and Signal
   Processing 64-65, 100-131, 2015.
.. [3] N. Sawalhi, R. B. Randall, "Signal pre-whitening using cepstrum editing (liftering)
   to enhance fault detection in rolling element bearings", Proc. 24th COMADEM, 2011.
.. [4] P. Borghesani, P. Pennacchi, R. B. Randall, N. Sawalhi, R. Ricci, "Application of
   cepstrum pre-whitening for the diagnosis of bearing faults under variable speed
   conditions", Mechanical Systems and Signal Processing 36(2), 370-384, 2013.

"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from gear_diag_node.dsp import fft
from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.residual import mesh_residual

__all__ = ['cepstral_prewhiten', 'synchronous_residual']


def _signal(x: np.ndarray, name: str = 'signal') -> np.ndarray:
    y = np.asarray(x)
    if y.ndim != 1 or y.shape[0] < 16:
        msg = f'{name} must be 1-D with at least 16 samples, got shape {y.shape}'
        raise DiagnosisError(msg)
    if y.dtype.kind not in 'fiu':
        msg = f'{name} must be numeric, got dtype {y.dtype}'
        raise DiagnosisError(msg)
    y = y.astype(np.float64)
    if not np.all(np.isfinite(y)):
        msg = f'{name} has {int((~np.isfinite(y)).sum())} non-finite samples'
        raise DiagnosisError(msg)
    return y


def cepstral_prewhiten(x: np.ndarray, *, floor_rel: float = 1e-12) -> np.ndarray:
    """Cepstral prewhitening: the signal with a flat spectrum and its own phase.

    Parameters
    ----------
    x : numpy.ndarray
        Real 1-D signal, any unit.
    floor_rel : float
        Spectral moduli below ``floor_rel`` times the largest are set to zero instead of
        being raised to one (bins with no signal at all, e.g. an exact zero padding, carry no
        phase), in ``[0, 1)``.

    Returns
    -------
    numpy.ndarray
        The prewhitened signal, same length; dimensionless, scaled to unit RMS.

    Raises
    ------
    DiagnosisError
        If ``x`` is not a finite 1-D signal of at least 16 samples, is constant, or
        ``floor_rel`` is outside ``[0, 1)``.

    Examples
    --------
    Prewhitening does not see the gain of a resonance, only the timing of the impulses:

    >>> rng = np.random.default_rng(0)
    >>> x = rng.standard_normal(4096)
    >>> y = np.convolve(x, [1.0, 0.9, 0.5], mode='same')
    >>> w1, w2 = cepstral_prewhiten(y), cepstral_prewhiten(3.0 * y)
    >>> bool(np.allclose(w1, w2))
    True

    """
    y = _signal(x)
    if not (math.isfinite(floor_rel) and 0.0 <= floor_rel < 1.0):
        msg = f'floor_rel={floor_rel!r} must be in [0, 1)'
        raise DiagnosisError(msg)
    y = y - y.mean()
    spec = fft.rfft(y)
    mag = np.abs(spec)
    top = float(mag.max())
    if not top > 0:
        msg = 'signal is constant: nothing to prewhiten'
        raise DiagnosisError(msg)
    keep = mag > floor_rel * top
    keep[0] = False  # the mean carries no phase
    white = np.zeros_like(spec)
    white[keep] = spec[keep] / mag[keep]
    out = fft.irfft(white, y.shape[0])
    rms = float(np.sqrt(np.mean(out * out)))
    return out / rms if rms > 0 else out


def synchronous_residual(x: np.ndarray, fs_hz: float, shaft_hz: Iterable[float]) -> np.ndarray:
    """Subtract the mean and the part periodic at each shaft rate (all its harmonics).

    Parameters
    ----------
    x : numpy.ndarray
        Real 1-D signal, any unit.
    fs_hz : float
        Sample rate, Hz.
    shaft_hz : iterable of float
        Rotation rates whose synchronous part is removed, Hz (e.g. pinion and gear). Each
        needs at least 8 revolutions in the window (the sidebands must be resolved).

    Returns
    -------
    numpy.ndarray
        The residual, same length and unit.

    Raises
    ------
    DiagnosisError
        If the signal is not finite 1-D, a rate is not in ``(0, fs/2)`` or the window
        holds fewer than 8 revolutions of a shaft.

    Examples
    --------
    >>> fs = 8192.0
    >>> t = np.arange(8192) / fs
    >>> shaft = sum(np.cos(2 * np.pi * k * 25.0 * t + k) for k in range(1, 30))
    >>> bearing = 0.1 * np.cos(2 * np.pi * 81.13 * t)
    >>> r = synchronous_residual(shaft + bearing, fs, [25.0])
    >>> bool(np.std(r - bearing) < 0.05 * np.std(bearing))
    True

    """
    y = _signal(x)
    rates = [float(f) for f in shaft_hz]
    if not rates:
        msg = 'shaft_hz must hold at least one shaft rate in Hz'
        raise DiagnosisError(msg)
    y = y - y.mean()
    for f in rates:
        if not (math.isfinite(f) and 0.0 < f < fs_hz / 2.0):
            msg = f'shaft_hz={f!r} must lie in (0, fs/2 = {fs_hz / 2:g}) Hz'
            raise DiagnosisError(msg)
        y = mesh_residual(y, fs_hz, f)
    return y
