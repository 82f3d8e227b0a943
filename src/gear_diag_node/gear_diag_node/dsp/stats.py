"""Time-domain condition indicators (Eqs. 15-17) and the time-synchronous average.

The one implementation of Eqs. 15-17 in the suite: the simulator's Table 2 comparison
(:mod:`gear_sim_node.model.stats`) uses these functions too.

A constant signal has no fluctuation: its RMS about the mean is 0, and the kurtosis (m4/m2^2),
S_a (E|x - m|^3 / (E|x - m|)^3) and crest factor (peak/RMS) are 0/0, undefined. They are
returned as NaN, never a number that would read as "less impulsive than a sine" (kurtosis
1.5): a dead sensor or a saturated channel must not look like a smooth healthy gear. (The
diagnosis refuses a constant window before computing them; ``Diagnosis.to_dict`` turns NaN
into ``None``.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gear_diag_node.dsp.errors import DiagnosisError

__all__ = [
    'SignalStats',
    'crest_factor',
    'kurtosis',
    'median',
    'rms',
    'sa',
    'signal_stats',
    'time_synchronous_average',
]


def median(x: np.ndarray, axis: int = -1, *, keepdims: bool = False) -> np.ndarray:
    """``numpy.median`` of finite values by one partition, a fraction of its overhead.

    The same numbers as ``numpy.median`` (the middle value, or the mean of the two middle
    ones) for finite input; no NaN handling. The detectors take dozens of medians of short
    arrays per window, where ``numpy.median``'s checks cost more than the partition.
    """
    x = np.asarray(x)
    n = x.shape[axis]
    k = n // 2
    if n % 2:
        mid = np.take(np.partition(x, k, axis=axis), [k], axis=axis)
    else:
        part = np.partition(x, (k - 1, k), axis=axis)
        mid = 0.5 * (np.take(part, [k - 1], axis=axis) + np.take(part, [k], axis=axis))
    return mid if keepdims else np.squeeze(mid, axis=axis)


def _centred(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 1 or x.shape[0] < 2:
        msg = f'signal must be 1-D with at least 2 samples, got shape {x.shape}'
        raise DiagnosisError(msg)
    return x - x.mean()


def rms(x: np.ndarray) -> float:
    """Root mean square about the mean, Eq. (15), in the signal's unit."""
    c = _centred(x)
    return float(np.sqrt(np.mean(c * c)))


def kurtosis(x: np.ndarray) -> float:
    """Kurtosis, Eq. (16): m4 / m2^2 about the mean (3 for Gaussian noise, 1.5 for a sine).

    NaN for a constant signal (0/0, see the module docstring).
    """
    c = _centred(x)
    c2 = c * c
    m2 = np.mean(c2)
    return float(np.mean(c2 * c2) / (m2 * m2)) if m2 > 0 else math.nan


def sa(x: np.ndarray) -> float:
    """Third-moment parameter S_a, Eq. (17): E|x - m|^3 / (E|x - m|)^3.

    Its value is pi for Gaussian noise (E|z|^3 = 2 sqrt(2/pi), E|z| = sqrt(2/pi)) and pi^2/6 for
    a sine; it grows faster than the kurtosis for sparse impulses. NaN for a constant signal.
    """
    a = np.abs(_centred(x))
    m1 = np.mean(a)
    return float(np.mean(a * a * a) / m1**3) if m1 > 0 else math.nan


def crest_factor(x: np.ndarray) -> float:
    """Peak of ``|x - mean|`` over the RMS (sqrt(2) for a sine); NaN for a constant signal."""
    c = _centred(x)
    r = np.sqrt(np.mean(c * c))
    return float(np.max(np.abs(c)) / r) if r > 0 else math.nan


@dataclass(frozen=True)
class SignalStats:
    """RMS (Eq. 15), kurtosis (Eq. 16), S_a (Eq. 17) and crest factor of one signal."""

    rms: float
    kurtosis: float
    sa: float
    crest_factor: float


def signal_stats(x: np.ndarray) -> SignalStats:
    """All four indicators of ``x`` (see :func:`rms`, :func:`kurtosis`, :func:`sa`).

    The same numbers as the four functions, from one centring of ``x`` and its powers (one
    pass of each instead of four: this runs on every streaming window).
    """
    c = _centred(x)
    a = np.abs(c)
    c2 = c * c
    m1, m2 = np.mean(a), np.mean(c2)
    r = math.sqrt(m2)
    if not m2 > 0:
        return SignalStats(rms=r, kurtosis=math.nan, sa=math.nan, crest_factor=math.nan)
    return SignalStats(rms=r, kurtosis=float(np.mean(c2 * c2) / (m2 * m2)),
                       sa=float(np.mean(a * c2) / m1**3), crest_factor=float(np.max(a) / r))


def time_synchronous_average(
    x: np.ndarray,
    fs_hz: float,
    shaft_hz: float,
    *,
    n_points: int | None = None,
    guard_samples: int = 0,
) -> tuple[np.ndarray, int]:
    """Average ``x`` over whole revolutions of a shaft turning at ``shaft_hz``.

    Each revolution is resampled (linear interpolation) onto ``n_points`` equally spaced
    angles, so a non-integer number of samples per revolution causes no drift; components
    not synchronous with the shaft average out as 1/sqrt(revolutions).

    Parameters
    ----------
    x : numpy.ndarray
        Signal.
    fs_hz : float
        Sample rate, Hz.
    shaft_hz : float
        Rotation frequency of the shaft, Hz.
    n_points : int, optional
        Points per revolution; default ``round(fs / shaft_hz)`` (the native resolution).
    guard_samples : int
        Revolutions overlapping the first or last ``guard_samples`` samples are left out
        (filter and decomposition end effects). Revolutions still start at whole periods
        from sample 0, so the phase of the profile does not depend on the guard.

    Returns
    -------
    profile : numpy.ndarray
        ``(n_points,)`` average over one revolution; point ``i`` is at ``i / n_points`` rev
        after the first sample.
    n_revolutions : int
        Whole revolutions averaged.

    Raises
    ------
    DiagnosisError
        If the signal holds less than one revolution.

    """
    x = np.asarray(x, dtype=np.float64)
    if not (shaft_hz > 0 and np.isfinite(shaft_hz)):
        msg = f'shaft_hz={shaft_hz!r} must be a positive number of Hz'
        raise DiagnosisError(msg)
    samples_per_rev = fs_hz / shaft_hz
    guard = int(guard_samples)
    if guard < 0 or 2 * guard >= x.shape[0]:
        msg = f'guard_samples={guard_samples} must be in [0, N/2) with N={x.shape[0]}'
        raise DiagnosisError(msg)
    first = int(np.ceil(guard / samples_per_rev))
    last = int(np.floor((x.shape[0] - 1 - guard) / samples_per_rev))  # exclusive
    n_revs = last - first
    if n_revs < 1:
        msg = (f'signal of {x.shape[0]} samples holds no whole revolution '
               f'({samples_per_rev:.1f} samples at shaft_hz={shaft_hz}) '
               f'outside guards of {guard} samples')
        raise DiagnosisError(msg)
    if n_points is None:
        n_points = max(8, round(samples_per_rev))
    revs = np.arange(first, last)[:, np.newaxis]
    phase = (revs + np.arange(n_points) / n_points) * samples_per_rev
    grid = np.interp(phase.ravel(), np.arange(x.shape[0]), x).reshape(n_revs, n_points)
    return grid.mean(axis=0), n_revs
