"""Scale-free features of a gear-mesh vibration, each with its own estimation noise.

A measurement and a simulation are compared on features that do not depend on the unit or
the gain of the measurement chain: levels in dB re the mesh lines, modulation depths and
moments. Every feature is computed on ``n`` non-overlapping Hann segments of ``segment_s``
seconds; the feature is the mean over the segments and its noise is the standard error of
that mean (scatter / sqrt(n)). The gap (:mod:`.gap`) weighs each difference by these noises,
so a feature that noise makes uncertain counts little, and the model's own output with
another noise seed or another length is at the noise of the features.

Views (the prefix of every feature name):

============  ==============================================================================
``line``      mesh harmonics h = 1 .. H: power of the line (+-1 bin) re the power of all
              H mesh lines (the reference of every level), dB
``bandmean``  mean PSD in log-spaced bands from 0.5 f_m to 0.45 fs times f_m, re the
              reference, dB:
              the spectral envelope (lines and broadband, shaped by the transfer path)
``bandmed``   median PSD of the same bands, same scaling: the broadband floor between lines
``sb``        sidebands at h f_m +- k f_shaft (k = 1, 2; pinion ``p`` and gear ``g``;
              h = 1 .. 3), lower plus upper, re the line, dB: once-per-turn modulation
``am``/``pm`` standard deviation of the amplitude (log) and phase (rad) demodulated from the
              band h f_m +- f_m / 2 (h = 1 .. 3), log10: AM grows alike at every h,
              phase modulation by a speed fluctuation grows in proportion to h
``env``       envelope spectrum (band 0.5 f_m .. 0.45 fs) at pinion and gear orders 1 .. 3,
              re the mean envelope, dB
``stat``      kurtosis (Eq. 16), S_a (Eq. 17) and crest factor of each segment
============  ==============================================================================

Every PSD bin is floored 120 dB below the mean PSD (the dynamic range of a good 24-bit
acquisition), so a noise-free simulation and a noise-free record compare finitely.

Statistics and envelopes come from the diagnosis library (:mod:`gear_diag_node.dsp.stats`,
:mod:`gear_diag_node.dsp.envelope`), the same code the diagnosis runs.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import scipy.fft
import scipy.signal

from gear_diag_node.dsp.angle import (
    angle_from_mesh_phase,
    mesh_harmonic_prominence,
    mesh_phase_edge_samples,
)
from gear_diag_node.dsp.envelope import bandpass_analytic, envelope_spectrum
from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.stats import crest_factor, kurtosis, sa
from gear_model_gap.errors import ModelGapError

__all__ = ['DYNAMIC_RANGE_DB', 'FeatureSet', 'FeatureSpec', 'PhaseModulationLine',
           'compute_features', 'feature_spec', 'phase_modulation_line']

#: Floor of every PSD bin below the mean PSD, dB (24-bit acquisition dynamic range).
DYNAMIC_RANGE_DB = 120.0
#: Log-spaced bands of the ``bandmean`` / ``bandmed`` views.
N_BANDS = 16
#: Mesh harmonics of the ``line`` view at most.
MAX_LINES = 12
_DB = 10.0 / math.log(10.0)


@dataclass(frozen=True)
class FeatureSpec:
    """What to compute for a rig: frequencies in Hz and the analysis segment.

    Attributes
    ----------
    fs_hz : float
        Sample rate, Hz.
    pinion_hz, gear_hz : float
        Shaft rates, Hz.
    teeth_pinion : int
        Pinion teeth (mesh frequency ``f_m = teeth_pinion * pinion_hz``).
    segment_s : float
        Segment length, s.
    """

    fs_hz: float
    pinion_hz: float
    gear_hz: float
    teeth_pinion: int
    segment_s: float

    @property
    def mesh_hz(self) -> float:
        """Mesh frequency f_m, Hz."""
        return self.teeth_pinion * self.pinion_hz

    @property
    def n_lines(self) -> int:
        """Mesh harmonics in the ``line`` view."""
        return min(MAX_LINES, int(0.45 * self.fs_hz / self.mesh_hz))

    def band_edges_hz(self) -> np.ndarray:
        """Edges of the ``bandmean`` / ``bandmed`` bands, Hz."""
        return np.geomspace(0.5 * self.mesh_hz, 0.45 * self.fs_hz, N_BANDS + 1)


def feature_spec(fs_hz: float, pinion_hz: float, teeth_pinion: int, teeth_gear: int, *,
                 segment_s: float | None = None) -> FeatureSpec:
    """Build a :class:`FeatureSpec`, checking that the rig can be analysed at ``fs_hz``.

    Parameters
    ----------
    fs_hz : float
        Sample rate, Hz.
    pinion_hz : float
        Pinion rate, Hz.
    teeth_pinion, teeth_gear : int
        Tooth counts.
    segment_s : float, optional
        Segment length, s. Default: a whole number of tooth-meshing periods (z_g / gcd(z_p,
        z_g) pinion revolutions, after which the same teeth mesh again) of at least 0.25 s,
        so a periodic signal gives identical segments and every line falls on a bin; when
        that period exceeds 1 s, the shortest segment of 4 gear revolutions and >= 0.25 s.

    Raises
    ------
    ModelGapError
        If a value is out of range or fewer than 3 mesh harmonics lie below 0.45 fs.
    """
    if not (math.isfinite(fs_hz) and fs_hz > 0):
        msg = f'fs_hz={fs_hz!r} must be a positive number of Hz'
        raise ModelGapError(msg)
    if not (math.isfinite(pinion_hz) and pinion_hz > 0):
        msg = f'pinion_hz={pinion_hz!r} must be a positive number of Hz'
        raise ModelGapError(msg)
    for name, z in (('teeth_pinion', teeth_pinion), ('teeth_gear', teeth_gear)):
        if not 8 <= int(z) <= 400:
            msg = f'{name}={z!r} is outside the expected range [8, 400]'
            raise ModelGapError(msg)
    gear_hz = pinion_hz * teeth_pinion / teeth_gear
    if segment_s is None:
        hunting_s = teeth_gear / math.gcd(int(teeth_pinion), int(teeth_gear)) / pinion_hz
        if hunting_s <= 1.0:
            seg = hunting_s * math.ceil(0.25 / hunting_s - 1e-9)
        else:
            seg = max(0.25, 4.0 / gear_hz)
    else:
        seg = float(segment_s)
    spec = FeatureSpec(float(fs_hz), float(pinion_hz), float(gear_hz), int(teeth_pinion),
                       float(seg))
    if spec.n_lines < 3:
        msg = (f'mesh frequency {spec.mesh_hz:.1f} Hz leaves {spec.n_lines} harmonics below '
               f'0.45 fs at fs_hz={fs_hz}; at least 3 are needed')
        raise ModelGapError(msg)
    return spec


@dataclass(frozen=True, eq=False)
class FeatureSet:
    """Features of one signal: values, their standard errors, and where each one looks.

    Attributes
    ----------
    names : tuple of str
        Feature names (see the module docstring).
    values, errors : numpy.ndarray
        Mean over the segments and its standard error, in the feature's unit.
    where : tuple of str
        Human-readable place of each feature (band in Hz, order, harmonic).
    n_segments : int
        Segments averaged.
    freq_hz, psd : numpy.ndarray
        Mean segment PSD (signal unit^2 / Hz), for plots.
    envelope_profile : numpy.ndarray
        Mean squared envelope over one pinion revolution (36 bins), re its mean, for
        locating a residual in the revolution.
    """

    names: tuple[str, ...]
    values: np.ndarray
    errors: np.ndarray
    where: tuple[str, ...]
    n_segments: int
    freq_hz: np.ndarray
    psd: np.ndarray
    envelope_profile: np.ndarray

    def as_dict(self) -> dict[str, float]:
        """Name -> value."""
        return {n: float(v) for n, v in zip(self.names, self.values, strict=True)}


def _bin_power(p: np.ndarray, df: float, f: float, half_bins: int = 1) -> float:
    i = int(round(f / df))
    lo, hi = max(i - half_bins, 0), min(i + half_bins + 1, p.size)
    return float(np.sum(p[lo:hi]) * df) if hi > lo else 0.0


def _segment_spectral(seg: np.ndarray, spec: FeatureSpec) -> tuple[list[float], np.ndarray]:
    """Line, band and sideband features of one segment, and its PSD."""
    n = seg.size
    w = np.hanning(n)
    fs = spec.fs_hz
    p = np.abs(np.fft.rfft((seg - seg.mean()) * w)) ** 2 * (2.0 / (fs * np.sum(w * w)))
    df = fs / n
    floor = 10.0 ** (-DYNAMIC_RANGE_DB / 10.0) * max(float(np.mean(p)), 1e-300)
    p = np.maximum(p, floor)
    fm = spec.mesh_hz
    lines = [_bin_power(p, df, h * fm) for h in range(1, spec.n_lines + 1)]
    # Reference: the power of all mesh lines together (the 1x line alone can be weak).
    p1 = float(np.sum(lines))
    out = [10.0 * math.log10(v / p1) for v in lines]
    f = np.arange(p.size) * df
    edges = spec.band_edges_hz()
    for k in range(N_BANDS):
        band = p[(f >= edges[k]) & (f < edges[k + 1])]
        if band.size == 0:
            band = p[[int(round(0.5 * (edges[k] + edges[k + 1]) / df))]]
        out.append(10.0 * math.log10(float(np.mean(band)) * fm / p1))
        out.append(10.0 * math.log10(float(np.median(band)) * fm / p1))
    for h in range(1, 4):
        line = lines[h - 1]
        for shaft in (spec.pinion_hz, spec.gear_hz):
            for k in (1, 2):
                s = _bin_power(p, df, h * fm - k * shaft) + _bin_power(p, df, h * fm + k * shaft)
                out.append(10.0 * math.log10(s / line))
    return out, p


def _names_where(spec: FeatureSpec) -> tuple[list[str], list[str]]:
    names, where = [], []
    fm = spec.mesh_hz
    for h in range(1, spec.n_lines + 1):
        names.append(f'line_h{h}')
        where.append(f'mesh harmonic {h} ({h * fm:.0f} Hz)')
    edges = spec.band_edges_hz()
    for k in range(N_BANDS):
        band = f'{edges[k]:.0f}-{edges[k + 1]:.0f} Hz'
        names += [f'bandmean_{k}', f'bandmed_{k}']
        where += [f'band {band} (level)', f'band {band} (floor between lines)']
    for h in range(1, 4):
        for shaft in ('p', 'g'):
            for k in (1, 2):
                names.append(f'sb_{shaft}{k}_h{h}')
                who = 'pinion' if shaft == 'p' else 'gear'
                where.append(f'{h}x mesh +- {k} {who} order')
    for kind in ('am', 'pm'):
        for h in range(1, 4):
            names.append(f'{kind}_h{h}')
            where.append(f'{"amplitude" if kind == "am" else "phase"} modulation of '
                         f'{h}x mesh ({h * fm:.0f} Hz)')
    for shaft in ('p', 'g'):
        for k in (1, 2, 3):
            names.append(f'env_{shaft}{k}')
            where.append(f'envelope at {"pinion" if shaft == "p" else "gear"} order {k}')
    names += ['stat_kurtosis', 'stat_sa', 'stat_crest']
    where += ['waveform kurtosis', 'waveform S_a', 'waveform crest factor']
    return names, where


def _baseband(spectrum: np.ndarray, n: int, fs: float, centre_hz: float, half_hz: float
              ) -> tuple[np.ndarray, float]:
    """Complex demodulate the band centre +- half of a record from its rfft.

    Returns the baseband analytic signal z(t) (the band's analytic signal times
    exp(-j 2 pi centre t)) sampled at the returned rate, which is just above twice the band
    (the band holds no more information): the cheap form of a band-pass, Hilbert transform
    and frequency shift.
    """
    df = fs / n
    c = int(round(centre_hz / df))
    w = int(half_hz / df)
    lo, hi = max(c - w, 1), min(c + w, spectrum.size - 1)
    m = scipy.fft.next_fast_len(2 * (hi - lo + 1))
    band = np.zeros(m, dtype=np.complex128)
    k = np.arange(lo, hi + 1) - c
    # A raised-cosine taper of 10 % at each edge (as the diagnosis band-pass does).
    u = np.abs(k) / max(w, 1)
    taper = np.where(u < 0.9, 1.0, 0.5 + 0.5 * np.cos(np.pi * (u - 0.9) / 0.1))
    band[k % m] = spectrum[lo:hi + 1] * taper * (2.0 / n)
    return np.fft.ifft(band) * m, m * df


def _modulation(spectrum: np.ndarray, n: int, spec: FeatureSpec, n_seg: int
                ) -> np.ndarray:
    """(segments, 6): log10 std of log-amplitude and of phase of the 1x..3x mesh bands.

    Complex demodulation (McFadden 1986) of h f_m +- f_m / 2; per segment the phase loses
    its linear trend (a constant speed error is a ramp, not a modulation).
    """
    fm, fs = spec.mesh_hz, spec.fs_hz
    out = np.empty((n_seg, 6))
    for j, h in enumerate(range(1, 4)):
        z, rate = _baseband(spectrum, n, fs, h * fm, min(0.5 * fm, 0.5 * fs - h * fm))
        step = z.size / n_seg
        log_amp = np.log(np.maximum(np.abs(z), 1e-300))
        phase = np.unwrap(np.angle(z))
        for s in range(n_seg):
            sl = slice(int(round(s * step)), int(round((s + 1) * step)))
            out[s, j] = math.log10(max(float(np.std(log_amp[sl])), 1e-12))
            ph = scipy.signal.detrend(phase[sl], type='linear')
            out[s, 3 + j] = math.log10(max(float(np.std(ph)), 1e-12))
    return out


def compute_features(signal: np.ndarray, spec: FeatureSpec, *, max_segments: int = 32
                     ) -> FeatureSet:
    """Compute the features of ``signal`` for the rig of ``spec``.

    Parameters
    ----------
    signal : numpy.ndarray
        1-D samples in any unit (only ratios are used).
    spec : FeatureSpec
        Rig frequencies and segment length.
    max_segments : int
        Use at most this many segments (the start of a long record).

    Raises
    ------
    ModelGapError
        If the signal is not finite, holds fewer than 4 segments, or is constant.
    """
    x = np.asarray(signal, dtype=np.float64).ravel()
    if not np.all(np.isfinite(x)):
        msg = 'signal holds NaN or infinite samples (expected finite samples)'
        raise ModelGapError(msg)
    # A fast FFT length within 0.2 % of the segment (a prime length is 10x slower).
    seg_len = scipy.fft.next_fast_len(int(round(spec.segment_s * spec.fs_hz)), real=True)
    n_seg = min(x.size // seg_len, int(max_segments))
    if n_seg < 4:
        msg = (f'signal has {x.size} samples = {x.size / spec.fs_hz:.3f} s; at least 4 '
               f'segments of segment_s={spec.segment_s:.3f} s are needed')
        raise ModelGapError(msg)
    x = x[:n_seg * seg_len]
    x = x - x.mean()
    if not np.any(x):
        msg = 'signal is constant (expected a vibration)'
        raise ModelGapError(msg)
    names, where = _names_where(spec)
    rows = []
    psd_sum = None
    for s in range(n_seg):
        seg = x[s * seg_len:(s + 1) * seg_len]
        vals, p = _segment_spectral(seg, spec)
        psd_sum = p if psd_sum is None else psd_sum + p
        rows.append(vals + [kurtosis(seg), sa(seg), crest_factor(seg)])
    spectral = np.array([r[:-3] for r in rows])
    stats = np.array([r[-3:] for r in rows])
    mod = _modulation(np.fft.rfft(x), x.size, spec, n_seg)
    env, profile = _envelope_orders(x, spec, n_seg, seg_len)
    table = np.hstack([spectral, mod, env, stats])
    if table.shape[1] != len(names):  # pragma: no cover - internal consistency
        msg = f'{table.shape[1]} feature columns for {len(names)} names'
        raise ModelGapError(msg)
    values = table.mean(axis=0)
    errors = table.std(axis=0, ddof=1) / math.sqrt(n_seg)
    freq = np.arange(psd_sum.size) * spec.fs_hz / seg_len
    return FeatureSet(names=tuple(names), values=values, errors=errors, where=tuple(where),
                      n_segments=n_seg, freq_hz=freq, psd=psd_sum / n_seg,
                      envelope_profile=profile)


def _envelope_orders(x: np.ndarray, spec: FeatureSpec, n_seg: int, seg_len: int
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(segments, 6) envelope-spectrum lines at shaft orders, and the revolution profile."""
    fs = spec.fs_hz
    band = bandpass_analytic(x, fs, 0.5 * spec.mesh_hz, 0.45 * fs, transition=0.1)
    env = band.envelope
    out = np.empty((n_seg, 6))
    for s in range(n_seg):
        e = env[s * seg_len:(s + 1) * seg_len]
        es = envelope_spectrum(e, fs)
        mean = max(float(e.mean()), 1e-300)
        for j, (shaft, k) in enumerate((('p', 1), ('p', 2), ('p', 3), ('g', 1), ('g', 2),
                                        ('g', 3))):
            fr = k * (spec.pinion_hz if shaft == 'p' else spec.gear_hz)
            i = int(round(fr / es.resolution_hz))
            a = float(np.max(es.amplitude[max(i - 1, 0):i + 2]))
            out[s, j] = 20.0 * math.log10(max(a / mean, 1e-6))
    # Squared envelope over the pinion revolution (angle from the record start).
    angle = (np.arange(env.size) / fs * spec.pinion_hz) % 1.0
    idx = np.minimum((angle * 36).astype(int), 35)
    e2 = env * env
    prof = np.bincount(idx, weights=e2, minlength=36) / np.maximum(
        np.bincount(idx, minlength=36), 1)
    return out, prof / max(float(prof.mean()), 1e-300)


#: False-alarm probability of the phase-modulation line search over its bins.
PM_LINE_ALPHA = 1e-3
#: Widest accepted ratio between the angle modulation read from two mesh harmonics.
PM_HARMONIC_RATIO = 4.0
#: Mesh harmonics whose angle modulation is compared with the tracked one's.
PM_HARMONICS = 4
#: Smallest speed depth eps a line must imply (the fitted effect's lower bound).
PM_MIN_DEPTH = 1e-5


@dataclass(frozen=True)
class PhaseModulationLine:
    """The strongest periodic modulation of the mesh phase, and whether it is a speed's.

    A speed fluctuation omega_0 (1 + eps cos 2 pi f_v t) modulates the shaft angle itself:
    every mesh harmonic k carries a phase-modulation line at f_v of index
    k beta_1, beta_1 = eps f_m / f_v (phase demodulation: McFadden 1986), so the angle
    read from any harmonic wobbles alike. An additive component (an interference line, a
    sideband of another source, an impulse train) instead disturbs the phase of one harmonic
    by its own ratio to that line, and the angles read from two harmonics disagree.

    Attributes
    ----------
    freq_hz : float
        Frequency of the line (0 when none is above its false-alarm threshold), Hz.
    beta_rad : float
        Its index in 1x mesh phase, beta_1, rad: the median of the readings (a deep
        modulation is read low at the higher harmonics; the fit starts at 1 and 3 times it).
    harmonic : int
        The harmonic the line was found on (0 when the mesh phase could not be tracked).
    checked : dict
        beta_1 read from that harmonic and from every other harmonic k <=
        :data:`PM_HARMONICS` whose phase noise lets the line be seen, rad.
    speed_like : bool
        A line above the threshold, and every reading within a factor
        :data:`PM_HARMONIC_RATIO` of their median.
    reason : str
        Why not, when ``speed_like`` is false.
    """

    freq_hz: float
    beta_rad: float
    harmonic: int
    checked: dict[int, float]
    speed_like: bool
    reason: str


#: Order-tracking passes of the mesh-phase angle (each resamples by the last angle).
PM_TRACKING_PASSES = 4
#: Line-to-floor magnitude ratio of a mesh harmonic clear enough to track (20 dB).
PM_TRACK_PROMINENCE = 10.0


def _mesh_phase_spectrum(x: np.ndarray, spec: FeatureSpec, teeth_gear: int,
                         harmonic: int | None) -> tuple[int, np.ndarray, np.ndarray]:
    """Amplitude spectrum (rad of 1x mesh phase) of the gear angle's wobble.

    The gear angle is tracked from one mesh harmonic (:func:`gear_diag_node.dsp.angle.
    angle_from_mesh_phase`: a pass band of +-3/4 of the gear rate, so no shaft sideband
    enters it) by iterated order tracking (Bonnardot et al. 2005): the record is resampled
    at uniform steps of the angle found, which narrows the line, and tracked again; the
    angles compose. A fluctuation deeper than the pass band is thus followed in a few
    passes. The ends are left out, the linear trend removed, Hann-windowed.
    """
    fs = spec.fs_hz
    k = harmonic
    if k is None:
        n_fft = scipy.fft.next_fast_len(x.size)
        mag = np.abs(scipy.fft.rfft(x - x.mean(), n_fft))
        ratio = mesh_harmonic_prominence(mag, fs, n_fft, spec.mesh_hz, spec.gear_hz,
                                         max_frequency_hz=0.45 * fs)
        # The lowest clear harmonic: a speed fluctuation deviates harmonic k by k eps f_m,
        # so the lowest one stays longest inside the pass band.
        clear = np.flatnonzero(ratio >= PM_TRACK_PROMINENCE)
        k = int(clear[0]) + 1 if clear.size else int(np.argmax(ratio)) + 1
    n = x.size
    grid = np.arange(n, dtype=np.float64)  # samples of the current (resampled) record
    revs = grid * (spec.gear_hz / fs)  # gear angle at the original samples, rev
    y = x
    for _ in range(PM_TRACKING_PASSES):
        step = angle_from_mesh_phase(y, fs, spec.gear_hz, teeth_gear, harmonic=k,
                                     max_frequency_hz=0.45 * fs)
        # The current record y was resampled at uniform steps of the angle so far: its
        # sample u sits at u(t) = revs(t) / (nominal rev per sample) of the original time t,
        # and the new pass measures the angle over u, so the angles compose through u(t).
        u_of_t = revs / (spec.gear_hz / fs)
        revs = np.interp(u_of_t, grid, step)
        uniform = np.linspace(revs[0], revs[-1], n)
        y = np.interp(uniform, revs, x)
    edge = mesh_phase_edge_samples(fs, spec.gear_hz)
    phase = scipy.signal.detrend(2.0 * math.pi * teeth_gear * revs[edge:n - edge],
                                 type='linear')
    w = np.hanning(phase.size)
    return k, np.fft.rfftfreq(phase.size, 1.0 / fs), np.abs(np.fft.rfft(phase * w)) * (
        2.0 / np.sum(w))


def phase_modulation_line(signal: np.ndarray, spec: FeatureSpec) -> PhaseModulationLine:
    """Find the strongest modulation line of the mesh phase and test it for a speed fluctuation.

    The line is searched from 0.2 Hz to half the gear rate (the tracker's pass band is flat
    to a quarter of it and closed at three quarters), bins within 2 of a pinion or gear
    order left out (an eccentric wheel modulates there). It is accepted when its power
    exceeds the level that noise alone exceeds with probability :data:`PM_LINE_ALPHA` in any
    of the M searched bins: for a Gaussian floor, a bin's power re the median times ln 2 is
    exponential, so the threshold is ln(M / alpha) / ln 2 in power re the median, and when
    it implies a depth of at least :data:`PM_MIN_DEPTH`. Then every other harmonic k <=
    :data:`PM_HARMONICS` where the line would be detectable must read the same beta_1
    (:class:`PhaseModulationLine`). A speed fluctuation faster than half the gear rate is
    not seen; one deeper than the pass band (eps z_g > ~0.5) is read low, by up to 4x in
    the tests, which is why the readings may differ by :data:`PM_HARMONIC_RATIO`.
    """
    x = np.asarray(signal, dtype=np.float64).ravel()
    fm = spec.mesh_hz
    teeth_gear = int(round(spec.teeth_pinion * spec.pinion_hz / spec.gear_hz))
    none = PhaseModulationLine(0.0, 0.0, 0, {}, False,
                               'no mesh-phase modulation line above the noise')
    try:
        k1, f, amp = _mesh_phase_spectrum(x, spec, teeth_gear, None)
    except DiagnosisError as exc:
        return dataclasses.replace(none, reason=f'the mesh phase cannot be tracked: {exc}')
    df = f[1] - f[0]
    ok = (f >= 0.2) & (f <= 0.5 * spec.gear_hz)
    for shaft in (spec.pinion_hz, spec.gear_hz):
        order = f / shaft
        ok &= np.abs(order - np.round(order)) * shaft > 2.0 * df
    m = int(np.count_nonzero(ok))
    if m < 8:
        return dataclasses.replace(none, harmonic=k1)
    factor = math.sqrt(math.log(m / PM_LINE_ALPHA) / math.log(2.0))
    i = np.flatnonzero(ok)[int(np.argmax(amp[ok]))]
    if amp[i] <= factor * float(np.median(amp[ok])):
        return dataclasses.replace(none, harmonic=k1)
    if amp[i] * f[i] / fm < PM_MIN_DEPTH:
        return dataclasses.replace(none, harmonic=k1, reason=(
            f'the mesh-phase line at {f[i]:.2f} Hz implies a speed depth '
            f'{amp[i] * f[i] / fm:.2g} below {PM_MIN_DEPTH:g}: numerical, not a speed'))

    def at_line(a: np.ndarray) -> float:
        return float(np.max(a[max(i - 1, 0):i + 2]))  # the line may straddle two bins

    beta = at_line(amp)
    readings = {k1: beta}
    for k in range(1, PM_HARMONICS + 1):
        if k == k1 or (k * fm + spec.gear_hz) >= 0.45 * spec.fs_hz:
            continue
        try:
            _, _, amp_k = _mesh_phase_spectrum(x, spec, teeth_gear, k)
        except DiagnosisError:
            continue
        if beta > factor * float(np.median(amp_k[ok])):  # else too noisy to see the line
            readings[k] = at_line(amp_k)
    # The median reading is the index; a speed fluctuation gives every harmonic the same
    # one, within what the tracker's pass band loses of a deep modulation.
    beta = float(np.median(list(readings.values())))
    reason = ''
    off = {k: b for k, b in readings.items()
           if not beta / PM_HARMONIC_RATIO <= b <= beta * PM_HARMONIC_RATIO}
    if off:
        reason = (f'the mesh-phase line at {f[i]:.2f} Hz reads beta_1 = '
                  + ', '.join(f'{b:.3g} rad from harmonic {k}' for k, b in readings.items())
                  + ': not a speed fluctuation, which moves the angle of every harmonic alike')
    checked = readings
    return PhaseModulationLine(float(f[i]), beta, k1, checked, not reason, reason)
