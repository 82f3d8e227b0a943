"""Impulses per revolution and the number H of healthy teeth between two spalled teeth.

Section 4.2 of the paper: two spalled teeth on a wheel with ``z`` teeth excite two impulses
per revolution of that wheel, ``(H + 1) t_m`` apart, where ``t_m = 1 / f_m`` is the tooth
mesh period and ``H`` the number of healthy teeth between them. Going the other way round the
wheel there are ``z - 2 - H`` healthy teeth, so only ``min(H, z - 2 - H)`` (the shorter way
round) can be told from the vibration; that is what is reported.

Method: the envelope is averaged synchronously over revolutions of the faulty shaft (which
keeps what repeats once per revolution and averages the rest away); its tooth-periodic part,
estimated as the median over the ``z`` tooth periods of the averaged revolution (a median, so
one or two spalled teeth do not bias it), is subtracted. In the residual, the largest local
maximum is the first impulse; the largest local maximum more than ``t_m / 2`` away from it is
the candidate second impulse, and the largest one at least ``t_m`` away from both is the
noise reference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.stats import median, time_synchronous_average

__all__ = ['ImpulseAnalysis', 'ImpulseKind', 'estimate_h', 'h_from_spacing']

ImpulseKind = Literal['none', 'single', 'double']


@dataclass(frozen=True, eq=False)
class ImpulseAnalysis:
    """Impulses found in one revolution of the faulty shaft.

    Attributes
    ----------
    kind : {'none', 'single', 'double'}
        No impulse standing out of the averaged revolution, one per revolution (single spalled
        tooth) or two (double-teeth spalling).
    h_estimate : int or None
        Healthy teeth between the two spalled teeth, the shorter way round; only for
        ``'double'``.
    h_raw : float or None
        ``spacing / t_m - 1`` before rounding.
    h_confidence : float
        In [0, 1]: ``1 - 2 |h_raw - h|`` (how close the spacing is to a whole number of mesh
        periods) times ``1 - p3 / p2`` (how clearly the second impulse stands above the next
        largest peak). 0 unless ``'double'``.
    impulse_interval_s : float or None
        Spacing of the two impulses the shorter way round (double), or the revolution period
        (single), s.
    peak_times_s : tuple of float
        Time within the averaged revolution of the impulses found, s.
    prominences : tuple of float
        Heights above the residual's median of the first, second and third peaks, envelope unit.
    noise_sd : float
        Robust standard deviation of the residual, envelope unit.
    profile : numpy.ndarray
        The averaged envelope over one revolution (tooth-periodic part included).
    residual : numpy.ndarray
        ``profile`` minus its tooth-periodic part, smoothed.
    period_s : float
        Revolution period used, s.
    mesh_period_s : float
        ``t_m``, s.
    teeth : int
        Tooth count of the faulty wheel.
    n_revolutions : int
        Revolutions averaged.

    """

    kind: ImpulseKind
    h_estimate: int | None
    h_raw: float | None
    h_confidence: float
    impulse_interval_s: float | None
    peak_times_s: tuple[float, ...]
    prominences: tuple[float, float, float]
    noise_sd: float
    profile: np.ndarray
    residual: np.ndarray
    period_s: float
    mesh_period_s: float
    teeth: int
    n_revolutions: int


def h_from_spacing(spacing_s: float, mesh_period_s: float, teeth: int) -> tuple[int, float]:
    """H from the spacing of two impulses: ``spacing / t_m - 1``, the shorter way round.

    Parameters
    ----------
    spacing_s : float
        Time from one impulse to the other, either way round, s.
    mesh_period_s : float
        Tooth mesh period t_m, s.
    teeth : int
        Tooth count ``z`` of the faulty wheel.

    Returns
    -------
    h : int
        ``min(H, z - 2 - H)`` with ``H = round(spacing / t_m - 1)``.
    h_raw : float
        The unrounded value, mapped the same way.

    Examples
    --------
    >>> h_from_spacing(0.005, 0.0025, 16)   # (H + 1) t_m = 2 t_m
    (1, 1.0)
    >>> h_from_spacing(0.0375, 0.0025, 16)  # the long way round: 15 t_m, H = 14 -> 0
    (0, 0.0)

    """
    if teeth < 3:
        msg = f'teeth={teeth} must be >= 3'
        raise DiagnosisError(msg)
    period = teeth * mesh_period_s
    s = math.fmod(spacing_s, period)
    s = min(s, period - s)
    raw = s / mesh_period_s - 1.0
    h = int(round(raw))
    h = max(0, min(h, teeth - 2 - h))
    return h, max(raw, 0.0)


def _circ_smooth(x: np.ndarray, width: int) -> np.ndarray:
    if width <= 1:
        return x
    kernel = np.ones(width) / width
    padded = np.concatenate([x[-width:], x, x[:width]])
    return np.convolve(padded, kernel, mode='same')[width:-width]


def _local_maxima(x: np.ndarray) -> np.ndarray:
    left = np.roll(x, 1)
    right = np.roll(x, -1)
    return np.flatnonzero((x > left) & (x >= right))


def _circ_dist(i: np.ndarray | int, j: int, n: int) -> np.ndarray:
    d = np.abs(np.asarray(i) - j) % n
    return np.minimum(d, n - d)


def estimate_h(
    envelope: np.ndarray,
    fs_hz: float,
    shaft_hz: float,
    teeth: int,
    *,
    min_peak_snr: float = 8.0,
    min_second_ratio: float = 0.3,
    min_second_over_third: float = 1.2,
    guard_s: float = 0.0,
) -> ImpulseAnalysis:
    """Find one or two impulses per revolution of the faulty shaft and estimate H.

    Parameters
    ----------
    envelope : numpy.ndarray
        Hilbert envelope of the band-passed signal.
    fs_hz : float
        Its sample rate, Hz.
    shaft_hz : float
        Rotation frequency of the faulty shaft, Hz (``t_m = 1 / (teeth * shaft_hz)``).
    teeth : int
        Tooth count of the faulty wheel.
    min_peak_snr : float
        The first impulse must stand this many robust standard deviations above the
        residual's median, or the kind is ``'none'``.
    min_second_ratio : float
        The second impulse must be at least this fraction of the first (two spalls of similar
        size give ~1; the ring-down of a single impulse is far smaller).
    min_second_over_third : float
        ... and this many times the next largest peak, so it is not just the largest of the
        noise peaks.
    guard_s : float
        Revolutions within this time of either end of the window are not averaged: the
        band-pass and the decomposition have end effects there.

    Returns
    -------
    ImpulseAnalysis

    Raises
    ------
    DiagnosisError
        If the envelope is shorter than one revolution or the arguments are out of range.

    """
    if int(teeth) != teeth or teeth < 3:
        msg = f'teeth={teeth!r} must be an integer >= 3'
        raise DiagnosisError(msg)
    teeth = int(teeth)
    period = 1.0 / shaft_hz
    t_m = period / teeth
    n_points = max(teeth * 16, round(fs_hz * period))
    # A whole number of points per tooth, so the tooth-periodic part is a reshape away.
    per_tooth = math.ceil(n_points / teeth)
    n_points = per_tooth * teeth
    # Never guard so much that less than one revolution is left.
    room = max(0, (len(envelope) - round(fs_hz * period)) // 2 - 1)
    guard = min(int(round(guard_s * fs_hz)), room)
    profile, n_revs = time_synchronous_average(envelope, fs_hz, shaft_hz, n_points=n_points,
                                               guard_samples=guard)
    tooth_part = median(profile.reshape(teeth, per_tooth), axis=0)
    residual = _circ_smooth(profile - np.tile(tooth_part, teeth), max(1, per_tooth // 8))
    base = float(median(residual))
    mad = float(median(np.abs(residual - base)))
    noise_sd = max(1.4826 * mad, float(np.max(np.abs(residual))) * 1e-9, 1e-300)

    maxima = _local_maxima(residual)
    dt = period / n_points
    exclude = per_tooth // 2
    p = [0.0, 0.0, 0.0]
    peaks: list[int] = []
    candidates = maxima
    for slot in range(3):
        if candidates.size == 0:
            break
        i = int(candidates[np.argmax(residual[candidates])])
        peaks.append(i)
        p[slot] = float(residual[i] - base)
        candidates = candidates[_circ_dist(candidates, i, n_points) > exclude]
        if slot == 1:
            # The noise reference keeps a whole mesh period away from both impulses, out of
            # the ring-down bumps of their envelopes.
            for j in peaks:
                candidates = candidates[_circ_dist(candidates, j, n_points) >= per_tooth]

    def result(kind: ImpulseKind, h: int | None = None, raw: float | None = None,
               conf: float = 0.0, interval: float | None = None,
               used: int = 0) -> ImpulseAnalysis:
        return ImpulseAnalysis(
            kind=kind, h_estimate=h, h_raw=raw, h_confidence=float(conf),
            impulse_interval_s=interval,
            peak_times_s=tuple(i * dt for i in peaks[:used]),
            prominences=(p[0], p[1], p[2]), noise_sd=noise_sd, profile=profile,
            residual=residual, period_s=period, mesh_period_s=t_m, teeth=teeth,
            n_revolutions=n_revs)

    if not peaks or p[0] < min_peak_snr * noise_sd:
        return result('none')
    second_ok = (len(peaks) >= 2 and p[1] >= min_second_ratio * p[0]
                 and p[1] >= min_peak_snr * noise_sd
                 and p[1] >= min_second_over_third * max(p[2], 0.0))
    if not second_ok:
        return result('single', interval=period, used=1)
    spacing = float(_circ_dist(peaks[1], peaks[0], n_points)) * dt
    h, raw = h_from_spacing(spacing, t_m, teeth)
    closeness = max(0.0, 1.0 - 2.0 * abs(raw - h))
    separation = max(0.0, 1.0 - max(p[2], 0.0) / p[1])
    return result('double', h=h, raw=raw, conf=closeness * separation, interval=spacing,
                  used=2)
