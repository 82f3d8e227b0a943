"""Shaft angle of every sample: from a tachometer, a speed signal or the mesh-line phase.

A synchronous average adds up the signal at the same shaft *angle*, not at the same time: if
the speed drifts by 0.2 % over 30 s at 1500 rpm, a constant-speed average is off by 1.5
revolutions at the end and smears everything. Every function here returns the shaft angle in
revolutions (``float64``, one value per sample, non-decreasing), which
:mod:`gear_diag_node.dsp.tsa` bins into angle bins. Revolution 0 starts at the reference:
the first once-per-revolution pulse, the start of the speed signal, or (mesh phase) an
arbitrary angle, since the mesh line repeats on every tooth and carries no absolute position.

Mesh phase (McFadden 1986 for the TSA; Bonnardot, El Badaoui, Randall, Daniere & Guillet
2005, MSSP 19, "Use of the acceleration signal of a gearbox in order to perform angular
resampling"): a tooth of a spur gear meshes ``z`` times per revolution, so the phase of the
mesh harmonic ``k z`` advances by ``2 pi k z`` per revolution. The line is isolated by a
zero-phase band-pass of width ``f_shaft`` centred on it (half-way to the first shaft-rate
sidebands, which would otherwise phase-modulate it), its analytic phase is unwrapped and
divided by ``2 pi k z``. The harmonic used is the one standing highest above the spectrum
around it, so noise moves the angle least. A slow speed drift (the line moves less than
``f_shaft / 2`` from its nominal frequency) is followed exactly; a jump is not.
"""

from __future__ import annotations

import math
import operator

import numpy as np

from gear_diag_node.dsp import fft
from gear_diag_node.dsp.errors import DiagnosisError

__all__ = ['MESH_PHASE_EDGE_REVOLUTIONS', 'angle_from_mesh_phase', 'angle_from_pulses',
           'angle_from_speed', 'constant_speed_angle', 'mesh_harmonic_prominence',
           'mesh_phase_edge_samples', 'strongest_mesh_harmonic']


def _positive(name: str, value: float) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        msg = f'{name}={value!r} must be a positive finite number'
        raise DiagnosisError(msg)
    return v


def constant_speed_angle(n: int, fs_hz: float, shaft_hz: float, *,
                         start_sample: int = 0) -> np.ndarray:
    """Angle of samples ``start_sample .. start_sample + n - 1`` at a constant speed.

    Parameters
    ----------
    n : int
        Number of samples.
    fs_hz : float
        Sample rate, Hz.
    shaft_hz : float
        Rotation frequency of the shaft, Hz.
    start_sample : int
        Index of the first sample from the reference (angle 0 at sample 0).

    Returns
    -------
    numpy.ndarray
        ``(n,)`` shaft angle, rev.
    """
    n = operator.index(n)
    fs = _positive('fs_hz', fs_hz)
    f = _positive('shaft_hz', shaft_hz)
    return (np.arange(n, dtype=np.float64) + float(start_sample)) * (f / fs)


def angle_from_speed(speed_hz: np.ndarray, fs_hz: float) -> np.ndarray:
    """Integrate a sampled shaft speed into the angle (trapezoidal rule).

    Parameters
    ----------
    speed_hz : numpy.ndarray
        Shaft rotation frequency at every sample, Hz (rev/s), all > 0.
    fs_hz : float
        Sample rate, Hz.

    Returns
    -------
    numpy.ndarray
        Shaft angle at every sample, rev, 0 at the first one.

    Raises
    ------
    DiagnosisError
        If the speed is not 1-D, not finite or not positive everywhere.
    """
    f = np.asarray(speed_hz, dtype=np.float64)
    fs = _positive('fs_hz', fs_hz)
    if f.ndim != 1 or f.shape[0] < 2:
        msg = f'speed_hz must be 1-D with at least 2 samples, got shape {f.shape}'
        raise DiagnosisError(msg)
    if not np.all(np.isfinite(f)) or float(f.min()) <= 0:
        msg = (f'speed_hz must be finite and > 0 Hz everywhere, got min {float(np.min(f))!r}')
        raise DiagnosisError(msg)
    out = np.empty_like(f)
    out[0] = 0.0
    np.cumsum(0.5 * (f[1:] + f[:-1]) / fs, out=out[1:])
    return out


def angle_from_pulses(pulse_samples: np.ndarray, n: int, *,
                      pulses_per_rev: int = 1) -> np.ndarray:
    """Angle from tachometer pulses (once per revolution, or ``pulses_per_rev`` times).

    Between pulses the angle is interpolated linearly (constant speed over one pulse
    interval); before the first and after the last pulse it is extrapolated with the speed of
    the nearest interval.

    Parameters
    ----------
    pulse_samples : numpy.ndarray
        Sample positions of the pulses (fractional allowed, e.g. from interpolated threshold
        crossings), strictly increasing, at least 2.
    n : int
        Number of signal samples.
    pulses_per_rev : int
        Pulses per revolution of the shaft.

    Returns
    -------
    numpy.ndarray
        ``(n,)`` shaft angle, rev; 0 at the first pulse (the once-per-revolution reference).

    Raises
    ------
    DiagnosisError
        If there are fewer than 2 pulses or they are not strictly increasing.
    """
    p = np.asarray(pulse_samples, dtype=np.float64)
    n = operator.index(n)
    ppr = operator.index(pulses_per_rev)
    if ppr < 1:
        msg = f'pulses_per_rev={pulses_per_rev!r} must be >= 1'
        raise DiagnosisError(msg)
    if p.ndim != 1 or p.shape[0] < 2:
        msg = f'pulse_samples must hold at least 2 pulses, got shape {p.shape}'
        raise DiagnosisError(msg)
    if not np.all(np.isfinite(p)) or np.any(np.diff(p) <= 0):
        msg = 'pulse_samples must be finite and strictly increasing'
        raise DiagnosisError(msg)
    revs = np.arange(p.shape[0], dtype=np.float64) / ppr
    i = np.arange(n, dtype=np.float64)
    out = np.interp(i, p, revs)
    first_rate = (revs[1] - revs[0]) / (p[1] - p[0])
    last_rate = (revs[-1] - revs[-2]) / (p[-1] - p[-2])
    before = i < p[0]
    after = i > p[-1]
    out[before] = (i[before] - p[0]) * first_rate
    out[after] = revs[-1] + (i[after] - p[-1]) * last_rate
    return out


def mesh_harmonic_prominence(spectrum_mag: np.ndarray, fs_hz: float, n_fft: int,
                             mesh_hz: float, shaft_hz: float, *, max_frequency_hz: float
                             ) -> np.ndarray:
    """How high each mesh harmonic's line stands above the spectrum beside it.

    The line's magnitude (largest bin within ``f_shaft / 4`` of ``k f_m``) re the median
    magnitude between ``f_shaft / 2`` and ``3 f_shaft / 2`` away on both sides (past the
    first shaft-rate sidebands there is only noise and the next sidebands).

    Returns
    -------
    numpy.ndarray
        ``(K,)`` magnitude ratio of harmonics k = 1 .. K (K the highest harmonic whose line
        and first sideband lie below ``max_frequency_hz``; 0 where no floor is available).
    """
    df = fs_hz / n_fft
    k_max = max(1, int((max_frequency_hz - shaft_hz) // mesh_hz))
    out = np.zeros(k_max)
    for k in range(1, k_max + 1):
        c = k * mesh_hz / df
        half = max(1, int(round(0.25 * shaft_hz / df)))
        i0 = int(round(c))
        line = float(np.max(spectrum_mag[max(0, i0 - half): i0 + half + 1]))
        lo, hi = 0.5 * shaft_hz / df, 1.5 * shaft_hz / df
        idx = np.concatenate([np.arange(int(c - hi), int(c - lo)),
                              np.arange(int(c + lo) + 1, int(c + hi) + 1)])
        idx = idx[(idx >= 0) & (idx < spectrum_mag.shape[0])]
        if idx.size:
            out[k - 1] = line / (float(np.median(spectrum_mag[idx])) + 1e-300)
    return out


def strongest_mesh_harmonic(spectrum_mag: np.ndarray, fs_hz: float, n_fft: int,
                            mesh_hz: float, shaft_hz: float, *, max_frequency_hz: float
                            ) -> int:
    """Mesh harmonic ``k`` whose line stands highest above the spectrum beside it.

    See :func:`mesh_harmonic_prominence`.
    """
    ratio = mesh_harmonic_prominence(spectrum_mag, fs_hz, n_fft, mesh_hz, shaft_hz,
                                     max_frequency_hz=max_frequency_hz)
    return int(np.argmax(ratio)) + 1


#: Revolutions at each end of a record whose mesh-phase angle the band-pass bends (it rings
#: for a few revolutions, and the record's ends are zero-padded): on a measured record the
#: angle of a half is 0.1 pitch off that of the whole at its first sample, 0.03 after one
#: revolution and < 1e-3 after three. Averages leave them out (:mod:`.tsa`); extrapolating
#: them instead does not work on a real rig, whose speed wanders within a few revolutions.
MESH_PHASE_EDGE_REVOLUTIONS = 3.0


def mesh_phase_edge_samples(fs_hz: float, shaft_hz: float) -> int:
    """Samples of :data:`MESH_PHASE_EDGE_REVOLUTIONS` at ``shaft_hz`` (left out at each end)."""
    return int(math.ceil(MESH_PHASE_EDGE_REVOLUTIONS * fs_hz / shaft_hz))


def angle_from_mesh_phase(
    x: np.ndarray,
    fs_hz: float,
    shaft_hz: float,
    teeth: int,
    *,
    harmonic: int | None = None,
    max_frequency_hz: float | None = None,
) -> np.ndarray:
    """Shaft angle from the phase of a tracked mesh harmonic (see the module docstring).

    Parameters
    ----------
    x : numpy.ndarray
        1-D vibration signal, any unit.
    fs_hz : float
        Sample rate, Hz.
    shaft_hz : float
        Nominal rotation frequency of the shaft whose tooth count is ``teeth``, Hz; the true
        one may drift slowly by up to ``f_shaft / (2 k)`` around it over the record.
    teeth : int
        Tooth count ``z`` of that shaft's wheel (mesh frequency ``z f_shaft``).
    harmonic : int, optional
        Mesh harmonic ``k`` to track; default the strongest one
        (:func:`strongest_mesh_harmonic`) below ``max_frequency_hz``.
    max_frequency_hz : float, optional
        Highest frequency searched for the harmonic; default ``fs / 2.56``.

    Returns
    -------
    numpy.ndarray
        ``(N,)`` shaft angle, rev, 0 at the first sample (an arbitrary reference).

    Raises
    ------
    DiagnosisError
        If the record holds fewer than 8 revolutions, the arguments are out of range, or the
        tracked phase runs backwards (no usable mesh line).

    References
    ----------
    Bonnardot et al. (2005), MSSP 19(4): 766-785.
    """
    y = np.asarray(x, dtype=np.float64)
    fs = _positive('fs_hz', fs_hz)
    f = _positive('shaft_hz', shaft_hz)
    z = operator.index(teeth)
    if z < 3:
        msg = f'teeth={teeth!r} must be >= 3'
        raise DiagnosisError(msg)
    if y.ndim != 1 or y.shape[0] * f / fs < 8:
        msg = (f'x must be 1-D and hold at least 8 revolutions of {f:g} Hz, got shape '
               f'{y.shape} at fs_hz={fs:g}')
        raise DiagnosisError(msg)
    fmax = fs / 2.56 if max_frequency_hz is None else float(max_frequency_hz)
    mesh = z * f
    if not mesh + f < min(fmax, fs / 2):
        msg = f'mesh frequency {mesh:g} Hz lies above max_frequency_hz={fmax:g}'
        raise DiagnosisError(msg)
    n = y.shape[0]
    n_fft = fft.next_fast_len(n)
    spec = fft.rfft(y - y.mean(), n_fft)
    k = (strongest_mesh_harmonic(np.abs(spec), fs, n_fft, mesh, f, max_frequency_hz=fmax)
         if harmonic is None else operator.index(harmonic))
    if k < 1 or (k * mesh + f / 2) >= fs / 2:
        msg = f'harmonic={harmonic!r} must be >= 1 with k*mesh below fs/2'
        raise DiagnosisError(msg)
    freqs = np.arange(spec.shape[0]) * fs / n_fft
    centre, half = k * mesh, 0.5 * f
    # Raised-cosine pass band of width f_shaft: flat within f/4, zero beyond 3f/4.
    u = np.clip((np.abs(freqs - centre) - 0.25 * f) / (0.5 * f), 0.0, 1.0)
    gain = 0.5 + 0.5 * np.cos(np.pi * u)
    gain[np.abs(freqs - centre) > 1.5 * half] = 0.0
    analytic_spec = np.zeros(n_fft, dtype=np.complex128)
    analytic_spec[: spec.shape[0]] = 2.0 * spec * gain
    analytic = fft.ifft(analytic_spec)[:n]
    phase = np.unwrap(np.angle(analytic))
    revs = (phase - phase[0]) / (2.0 * np.pi * k * z)
    if revs[-1] <= 0 or np.any(np.diff(revs) < -0.25 / z):
        msg = (f'the phase of mesh harmonic {k} ({centre:g} Hz) does not advance steadily: '
               'no usable mesh line for the angle')
        raise DiagnosisError(msg)
    # Small backward steps (noise at a deep amplitude minimum) would break the binning.
    return np.maximum.accumulate(revs)
