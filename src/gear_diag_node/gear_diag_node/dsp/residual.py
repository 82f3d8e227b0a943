"""Mesh-harmonic residual: the window with its tooth-periodic part removed.

Every tooth pair of a spur gear excites the same response once per mesh period t_m = 1/f_m:
the stiffness steps where pairs enter and leave contact, the transmission error of Eq. 13.
That part of the signal is periodic at t_m, so it is the sum of the mesh harmonics k f_m,
k = 1, 2, ... A spalled tooth changes the response once per revolution of its shaft, so it
appears as sidebands k f_m +- j f_shaft and is left out of that sum. Subtracting the mesh
harmonics therefore leaves the "residual signal" of gear diagnostics (McFadden 1986; Randall,
*Vibration-based Condition Monitoring*, 2011, Sec. 5.3): noise plus what is not the same on
every tooth.

Why the diagnosis needs it: the step changes of k_m at every tooth engagement are impulsive
(the simulated healthy pinion has kurtosis ~9.9 at 1500 rpm, the paper's SIM column 10.4), and
they are strongest in the high bands, so the Fast Kurtogram's maximum is the mesh impulse train
common to all teeth, not the spall, as soon as a little noise is added. Its envelope then shows
the mesh rate, not the shaft rate. On the residual, the most impulsive band is the spall's.
The statistics of Eqs. 15-17 are still computed on the raw window (they are the paper's).

Method: the complex amplitude of each harmonic is the Hann-weighted projection
``a_k = sum_n w_n y_n exp(-j 2 pi k f_m n / fs) / sum_n w_n`` (y = x - mean(x)); the residual is
``y_n - sum_k 2 Re(a_k exp(+j 2 pi k f_m n / fs))``. With hundreds of mesh periods in a window
the Hann weighting keeps the nearest sidebands (f_shaft away, i.e. f_shaft T cycles per
window) out of the estimate. The harmonic phases are carried on a phase grid: the
samples are spread onto a grid of 16,384 points per mesh period by linear
interpolation (adjoint), one FFT of the grid gives every a_k at once, and the periodic part is
read back by linear interpolation from its inverse FFT; both steps are corrected for the
interpolation's response sinc^2(k/M), which leaves errors ~ (k/M)^2 ~ 1e-5 of each harmonic.
The two passes over the samples are compiled loops (:mod:`._residual_kernels`) that compute
each sample's phase where they use it, with numpy's operations in numpy's order (the same
residual bit for bit). For 65,536 samples a residual takes 0.92 ms at any speed; with numpy
it took 1.02-1.06 ms at a constant speed (its phase geometry cached) and 1.52-1.59 ms for a
speed that changes from window to window, as the refined shaft rates do (one core, A/B in
one session, 2026-12-24).
"""

from __future__ import annotations

import math

import numpy as np

from gear_diag_node.dsp.envelope import hann
from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.kernels import KERNELS

__all__ = ['mesh_harmonic_amplitudes', 'mesh_residual']


#: Points per mesh period of the phase grid (the harmonics go up to K ~ 80: >= 200 per cycle).
PHASE_GRID = 16384


def _kernel_response(n_harm: int) -> np.ndarray:
    """Fourier response sinc^2(k / M) of linear interpolation on the grid, k = 1 .. K."""
    return np.sinc(np.arange(1, n_harm + 1) / PHASE_GRID) ** 2


def _check(x: np.ndarray, fs_hz: float, mesh_hz: float) -> int:
    if x.ndim != 1 or x.shape[0] < 16:
        msg = f'signal must be 1-D with at least 16 samples, got shape {x.shape}'
        raise DiagnosisError(msg)
    if not (math.isfinite(fs_hz) and fs_hz > 0):
        msg = f'fs_hz={fs_hz!r} must be a positive number of Hz'
        raise DiagnosisError(msg)
    if not (math.isfinite(mesh_hz) and 0 < mesh_hz < fs_hz / 2):
        msg = f'mesh_hz={mesh_hz!r} must lie in (0, fs/2 = {fs_hz / 2:g}) Hz'
        raise DiagnosisError(msg)
    periods = x.shape[0] * mesh_hz / fs_hz
    if periods < 8:
        msg = (f'the window holds {periods:.1f} mesh periods; at least 8 are needed to '
               'separate the mesh harmonics from the shaft-rate sidebands')
        raise DiagnosisError(msg)
    # Harmonics whose line (half a mesh spacing wide) lies below Nyquist.
    return int(math.floor((fs_hz / 2 - mesh_hz / 2) / mesh_hz))


def _amplitudes(y: np.ndarray, fs_hz: float, mesh_hz: float) -> np.ndarray:
    """The a_k of the mean-removed, C-contiguous float64 ``y``: see the module docstring."""
    n_harm = _check(y, fs_hz, mesh_hz)
    w = hann(y.shape[0])
    lower, upper = np.empty(PHASE_GRID), np.empty(PHASE_GRID)
    KERNELS.phase_grid_spread(y, w, mesh_hz / fs_hz, lower, upper)
    grid = lower + np.roll(upper, 1)
    spectrum = np.fft.rfft(grid)[1:n_harm + 1]
    return spectrum / (_kernel_response(n_harm) * float(w.sum()))


def mesh_harmonic_amplitudes(x: np.ndarray, fs_hz: float, mesh_hz: float) -> np.ndarray:
    """Complex amplitudes a_k of the mesh harmonics k f_m, k = 1 .. K, below Nyquist.

    Parameters
    ----------
    x : numpy.ndarray
        1-D signal, any unit (here m/s^2).
    fs_hz : float
        Sample rate, Hz.
    mesh_hz : float
        Mesh frequency f_m = z_p f_pinion, Hz.

    Returns
    -------
    numpy.ndarray
        complex (K,): the harmonic k is ``2 Re(a_k exp(j 2 pi k f_m t))`` in the unit of ``x``
        (``2 |a_k|`` is its amplitude).
    """
    y = np.asarray(x, dtype=float)
    return _amplitudes(y - y.mean(), float(fs_hz), float(mesh_hz))


def mesh_residual(x: np.ndarray, fs_hz: float, mesh_hz: float) -> np.ndarray:
    """Return ``x`` minus its mean and its mesh harmonics (the tooth-periodic part).

    Parameters
    ----------
    x : numpy.ndarray
        1-D signal, any unit (here m/s^2).
    fs_hz : float
        Sample rate, Hz.
    mesh_hz : float
        Mesh frequency f_m = z_p f_pinion, Hz; it must be accurate to a small fraction of
        ``fs / (K N)`` (K harmonics, N samples) for the highest harmonics to cancel, which a
        given speed or a tachometer provides; an estimated one removes the lower harmonics.

    Returns
    -------
    numpy.ndarray
        The residual, same length and unit as ``x``.

    Raises
    ------
    DiagnosisError
        If ``x`` is not 1-D, ``fs_hz`` or ``mesh_hz`` is out of range, or the window holds
        fewer than 8 mesh periods.

    Examples
    --------
    >>> fs, fm = 65536.0, 400.0
    >>> t = np.arange(65536) / fs
    >>> mesh = np.cos(2 * np.pi * fm * t) + 0.5 * np.cos(2 * np.pi * 3 * fm * t + 1.0)
    >>> sideband = 0.01 * np.cos(2 * np.pi * (fm + 25.0) * t)
    >>> r = mesh_residual(mesh + sideband, fs, fm)
    >>> bool(np.std(r - sideband) < 1e-3 * np.std(mesh))
    True
    """
    y = np.asarray(x, dtype=float)
    y = y - y.mean()
    fs, fm = float(fs_hz), float(mesh_hz)
    coeffs = _amplitudes(y, fs, fm)
    c = np.zeros(PHASE_GRID // 2 + 1, dtype=complex)
    c[1:coeffs.shape[0] + 1] = coeffs / _kernel_response(coeffs.shape[0]) * PHASE_GRID
    periodic = np.fft.irfft(c, PHASE_GRID)
    KERNELS.phase_grid_read(y, periodic, fm / fs, y)  # in place: y is this call's own copy
    return y
