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
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.fft
import scipy.interpolate
import scipy.ndimage
import scipy.optimize
import scipy.signal
import scipy.special

from gear_diag_node.dsp.angle import (
    angle_from_mesh_phase,
    mesh_harmonic_prominence,
    mesh_phase_edge_samples,
)
from gear_diag_node.dsp.envelope import bandpass_analytic, envelope_spectrum
from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.stats import crest_factor, kurtosis, sa
from gear_model_gap.errors import ModelGapError

__all__ = ['DYNAMIC_RANGE_DB', 'MIN_SHAFT_MODULATION', 'FeatureSet', 'FeatureSpec',
           'NonSynchronousExcess', 'PhaseModulationLine', 'ShaftModulation',
           'band_limited_reader', 'compute_features', 'feature_spec', 'line_view_contamination',
           'nonsynchronous_excess', 'off_grid_lines', 'phase_modulation_line',
           'remove_nonsynchronous_lines', 'shaft_modulation', 'spline_reader']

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


def _line_view_terms(p: np.ndarray, df: float, spec: FeatureSpec
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Power and reference of every ``line`` and ``sb`` feature from one PSD.

    Returns ``(line, line_ref, sideband, sideband_ref)`` (unit^2): line h is the power of
    h f_m +- 1 bin re the power of all mesh lines together (the 1x line alone can be weak);
    sideband (h, shaft, k) is the power at h f_m - k f_shaft plus at h f_m + k f_shaft re
    line h, in the order of the feature names.
    """
    fm = spec.mesh_hz
    lines = np.array([_bin_power(p, df, h * fm) for h in range(1, spec.n_lines + 1)])
    sidebands, refs = [], []
    for h in range(1, 4):
        for shaft in (spec.pinion_hz, spec.gear_hz):
            for k in (1, 2):
                sidebands.append(_bin_power(p, df, h * fm - k * shaft)
                                 + _bin_power(p, df, h * fm + k * shaft))
                refs.append(lines[h - 1])
    return (lines, np.full(lines.size, float(np.sum(lines))), np.array(sidebands),
            np.array(refs))


def _segment_spectral(seg: np.ndarray, spec: FeatureSpec) -> tuple[list[float], np.ndarray]:
    """Line, band and sideband features of one segment, and its PSD."""
    n = seg.size
    w = np.hanning(n)
    fs = spec.fs_hz
    p = np.abs(np.fft.rfft((seg - seg.mean()) * w)) ** 2 * (2.0 / (fs * np.sum(w * w)))
    df = fs / n
    floor = 10.0 ** (-DYNAMIC_RANGE_DB / 10.0) * max(float(np.mean(p)), 1e-300)
    p = np.maximum(p, floor)
    lines, p1, sidebands, sb_refs = _line_view_terms(p, df, spec)
    out = list(10.0 * np.log10(lines / p1))
    f = np.arange(p.size) * df
    edges = spec.band_edges_hz()
    for k in range(N_BANDS):
        band = p[(f >= edges[k]) & (f < edges[k + 1])]
        if band.size == 0:
            band = p[[int(round(0.5 * (edges[k] + edges[k + 1]) / df))]]
        out.append(10.0 * math.log10(float(np.mean(band)) * spec.mesh_hz / p1[0]))
        out.append(10.0 * math.log10(float(np.median(band)) * spec.mesh_hz / p1[0]))
    out += list(10.0 * np.log10(sidebands / sb_refs))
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


def _segment_length(spec: FeatureSpec) -> int:
    """Samples per segment: a fast FFT length within 0.2 % of ``segment_s``.

    (A prime length is 10x slower.)
    """
    return scipy.fft.next_fast_len(int(round(spec.segment_s * spec.fs_hz)), real=True)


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
    seg_len = _segment_length(spec)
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
#: Widest ratio between the two highest readings of the index, one of them harmonic 1's,
#: for it to count as read in full. The tracker reads a modulation low where the deviation
#: k beta_1 f_v exceeds the band it follows, more so the higher the harmonic (a 9 %
#: fluctuation at 8 Hz, 3000 rpm: 3.5, 1.3, 0.6 rad from harmonics 1-3; 1.88 % there: 1.86
#: from all three): harmonic 1 deviates least, and another agreeing with it at the top
#: confirms it. Two higher harmonics can agree while both read low (study case 100: 0.40
#: and 0.33 rad from harmonics 11 and 4 for 1.4 rad), so harmonic 1 must be one of the two.
PM_READINGS_AGREE = 1.25
#: Smallest speed depth eps a line must imply (the fitted effect's lower bound).
PM_MIN_DEPTH = 1e-5
#: Frequency deviation, re the gear rate, that the mesh-phase tracker follows in one pass
#: (its pass band is flat to a quarter of the gear rate): a harmonic k whose deviation
#: k beta_1 f_v exceeds it may lose a deep speed fluctuation and read it low.
PM_TRACKED_DEVIATION = 0.25
#: A speed fluctuation of index b at a mesh harmonic leaves 1 - J0(b)^2 of that harmonic's
#: power outside its carrier (the Bessel spectrum of phase modulation); the record's most
#: prominent harmonic must show at least this fraction of what the read index predicts
#: (the index is read low, never high, so the prediction is not too high for a speed).
PM_CARRIER_RATIO = 0.25
#: A line whose Hann peak lies within this many bins of 0 Hz (cycles in the wobble) is also
#: read by a least-squares sinusoid (:func:`_few_cycle_sine_fit`) searched from 0.2 Hz to
#: one bin beyond: there the main lobes of the Hann window (+-2 bins) and of the linear
#: trend taken out (+-2 bins) overlap, and the peak moves (a line of 0.50 Hz in a 1.84-s
#: wobble, 0.92 cycles, peaks at 1.63 Hz, the first bin searched, and is read 3x low).
PM_FEW_CYCLES = 4.0


@dataclass(frozen=True)
class ShaftModulation:
    """Amplitude and phase modulation of the strongest mesh harmonic at the shaft rates.

    Read by amplitude and phase demodulation of the meshing vibration (McFadden 1986,
    "Detecting fatigue cracks in gears by amplitude and phase demodulation of the meshing
    vibration", J. Vib. Acoust. 108): the harmonic ``k`` and the band within half a mesh
    order of it are taken as an analytic signal; its phase, less its linear trend (the
    carrier), and its amplitude re its mean are fitted by least squares with a cosine and
    a sine at the pinion and at the gear rate, both at once. An eccentric wheel that moves
    the mesh timing by ``beta sin psi / (2 pi f_m)`` gives harmonic ``k`` the phase
    modulation ``k beta``; a force modulation ``1 + m cos psi`` the amplitude modulation
    ``m``. The strongest harmonic is used because the weak ones are in the noise of the
    others (at 4500 rpm the first lies 40 dB under the fourth).

    Attributes
    ----------
    harmonic : int
        The mesh harmonic read (0: none could be).
    pm_rad, am_depth : dict
        ``{'pinion': ..., 'gear': ...}``: the phase-modulation index re the 1x mesh phase,
        rad, and the amplitude-modulation depth, at each shaft's rate.
    pm_noise_rad, am_noise : float
        Their noise: the median amplitude per bin of what the fit leaves (index re 1x,
        rad; depth), near the shaft rates and away from their orders.
    """

    harmonic: int
    pm_rad: dict[str, float]
    am_depth: dict[str, float]
    pm_noise_rad: float = math.inf
    am_noise: float = math.inf

    def significant(self, kind: str, shaft: str) -> bool:
        """Whether a reading (``'pm'`` or ``'am'``) stands above its noise.

        Above the level the median noise amplitude of a bin is exceeded by with probability
        :data:`PM_LINE_ALPHA` / 4 (two readings of two shafts; a bin's amplitude over its
        median is Rayleigh: P(A > c A_med) = 2^(-c^2)), the test of
        :func:`phase_modulation_line` at these four frequencies; and at least
        :data:`MIN_SHAFT_MODULATION` (a noise-free simulation reads 1e-7 above a noise of
        1e-9: numerics, not a wheel).
        """
        value = (self.pm_rad if kind == 'pm' else self.am_depth)[shaft]
        noise = self.pm_noise_rad if kind == 'pm' else self.am_noise
        return value > max(math.sqrt(math.log(4.0 / PM_LINE_ALPHA) / math.log(2.0)) * noise,
                           MIN_SHAFT_MODULATION)


#: Smallest shaft-rate modulation read as one (index rad, depth): the smallest depth an
#: eccentricity of the library has; a mesh-timing index of 1e-3 rad moves the mesh by
#: 0.016 % of a pitch.
MIN_SHAFT_MODULATION = 1e-3
#: Fraction of the record left out at each end of the demodulated harmonic (end effects).
DEMODULATION_EDGE = 0.1


def shaft_modulation(signal: np.ndarray, spec: FeatureSpec) -> ShaftModulation:
    """The modulation of the strongest mesh harmonic at the shaft rates.

    See :class:`ShaftModulation`.
    """
    x = np.asarray(signal, dtype=np.float64).ravel()
    n = x.size
    fs, fm = spec.fs_hz, spec.mesh_hz
    none = ShaftModulation(0, {'pinion': 0.0, 'gear': 0.0}, {'pinion': 0.0, 'gear': 0.0})
    spectrum = np.fft.fft(x - x.mean())
    f = np.fft.fftfreq(n, 1.0 / fs)
    harmonics = [k for k in range(1, MAX_LINES * 4 + 1) if (k + 0.5) * fm < 0.45 * fs]
    edge = int(DEMODULATION_EDGE * n)
    if not harmonics or n - 2 * edge < 8:
        return none
    df = fs / n
    k = max(harmonics, key=lambda h: float(np.abs(spectrum[int(round(h * fm / df))])))
    analytic = np.fft.ifft(np.where((f > (k - 0.5) * fm) & (f < (k + 0.5) * fm), spectrum, 0.0))
    analytic = analytic[edge:n - edge]
    t = np.arange(edge, n - edge) / fs
    rates = {'pinion': spec.pinion_hz, 'gear': spec.gear_hz}
    design = [np.ones_like(t), t - t.mean()]
    for rate in rates.values():
        design += [np.cos(2.0 * math.pi * rate * t), np.sin(2.0 * math.pi * rate * t)]
    a = np.array(design).T
    amp = np.abs(analytic)
    if not np.all(amp > 0):
        return none
    phase = np.unwrap(np.angle(analytic))
    phase_coef = np.linalg.lstsq(a, phase, rcond=None)[0]
    amp_coef = np.linalg.lstsq(a, amp / amp.mean(), rcond=None)[0]
    pm, am = {}, {}
    for i, name in enumerate(rates):
        pm[name] = math.hypot(phase_coef[2 + 2 * i], phase_coef[3 + 2 * i]) / k
        am[name] = math.hypot(amp_coef[2 + 2 * i], amp_coef[3 + 2 * i])
    # The noise of a reading: the median amplitude of what the fit leaves, per bin of a Hann
    # spectrum, between half the gear rate and three times the pinion rate, away from both
    # shafts' orders (where other modulations of the machine are).
    w = np.hanning(t.size)
    freq = np.fft.rfftfreq(t.size, 1.0 / fs)
    keep = (freq >= 0.5 * spec.gear_hz) & (freq <= 3.0 * spec.pinion_hz)
    for rate in rates.values():
        order = freq / rate
        keep &= np.abs(order - np.round(order)) * rate > 2.0 * (freq[1] - freq[0])
    band = []
    for resid in (phase - a @ phase_coef, amp / amp.mean() - a @ amp_coef):
        spec_r = np.abs(np.fft.rfft(resid * w)) * (2.0 / np.sum(w))
        band.append(float(np.median(spec_r[keep])) if np.any(keep) else math.inf)
    return ShaftModulation(k, pm, am, band[0] / k, band[1])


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
    phase_rad : float
        Phase phi of the speed omega_0 (1 + eps cos(2 pi f t + phi)) that would make the line,
        t from the record's first sample, rad (0 when there is no line).
    full_index_rad : float
        beta_1 where the two highest readings (of those not set aside as lost), one of them
        from harmonic 1, agree within :data:`PM_READINGS_AGREE`: the index read in full,
        not low; else 0.
    sine_fit : tuple of float
        (frequency Hz, beta_1 rad, phi rad) of the least-squares sinusoid with a linear trend
        (:func:`_few_cycle_sine_fit`) when the line lies within :data:`PM_FEW_CYCLES` bins
        of 0 Hz, where the Hann reading is biased; else empty.
    """

    freq_hz: float
    beta_rad: float
    harmonic: int
    checked: dict[int, float]
    speed_like: bool
    reason: str
    phase_rad: float = 0.0
    full_index_rad: float = 0.0
    sine_fit: tuple[float, ...] = ()


#: Order-tracking passes of the mesh-phase angle (each resamples by the last angle).
PM_TRACKING_PASSES = 4
#: Line-to-floor magnitude ratio of a mesh harmonic clear enough to track (20 dB).
PM_TRACK_PROMINENCE = 10.0


def _teeth_gear(spec: FeatureSpec) -> int:
    return int(round(spec.teeth_pinion * spec.pinion_hz / spec.gear_hz))


def _tracked_gear_angle(x: np.ndarray, spec: FeatureSpec, harmonic: int | None
                        ) -> tuple[int, np.ndarray]:
    """Gear angle (rev, per sample) tracked from one mesh harmonic, and that harmonic.

    :func:`gear_diag_node.dsp.angle.angle_from_mesh_phase` (a pass band of +-3/4 of the gear
    rate, so no shaft sideband enters it), iterated as order tracking (Bonnardot et al.
    2005): the record is resampled at uniform steps of the angle found, which narrows the
    line, and tracked again; the angles compose, so a fluctuation deeper than the pass band
    is followed in a few passes. Default harmonic: the lowest clear one (line at least
    :data:`PM_TRACK_PROMINENCE` above the spectrum beside it), since a speed fluctuation
    deviates harmonic k by k eps f_m; else the most prominent.

    Raises
    ------
    DiagnosisError
        If the mesh phase cannot be tracked (no usable line).
    """
    fs = spec.fs_hz
    teeth_gear = _teeth_gear(spec)
    k = harmonic
    if k is None:
        n_fft = scipy.fft.next_fast_len(x.size)
        mag = np.abs(scipy.fft.rfft(x - x.mean(), n_fft))
        ratio = mesh_harmonic_prominence(mag, fs, n_fft, spec.mesh_hz, spec.gear_hz,
                                         max_frequency_hz=0.45 * fs)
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
        revs = np.interp(revs / (spec.gear_hz / fs), grid, step)
        y = np.interp(np.linspace(revs[0], revs[-1], n), revs, x)
    return k, revs


def _mesh_phase_wobble(x: np.ndarray, spec: FeatureSpec, harmonic: int | None
                       ) -> tuple[int, int, np.ndarray]:
    """The tracked gear angle's wobble in 1x mesh phase, rad, and where it starts.

    The angle of :func:`_tracked_gear_angle` times the gear's teeth, its ends left out,
    linear trend removed. Returns the harmonic tracked, the first sample kept and the wobble.
    """
    k, revs = _tracked_gear_angle(x, spec, harmonic)
    edge = mesh_phase_edge_samples(spec.fs_hz, spec.gear_hz)
    phase = scipy.signal.detrend(2.0 * math.pi * _teeth_gear(spec) * revs[edge:x.size - edge],
                                 type='linear')
    return k, edge, phase


def _amplitude_spectrum(phase: np.ndarray, fs_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies and Hann-windowed amplitude spectrum (rad) of a mesh-phase wobble."""
    w = np.hanning(phase.size)
    return np.fft.rfftfreq(phase.size, 1.0 / fs_hz), np.abs(np.fft.rfft(phase * w)) * (
        2.0 / np.sum(w))


def _mesh_phase_spectrum(x: np.ndarray, spec: FeatureSpec, harmonic: int | None
                         ) -> tuple[int, np.ndarray, np.ndarray]:
    """Amplitude spectrum (rad of 1x mesh phase) of the tracked gear angle's wobble."""
    k, _, phase = _mesh_phase_wobble(x, spec, harmonic)
    return (k, *_amplitude_spectrum(phase, spec.fs_hz))


def _speed_phase(phase: np.ndarray, edge: int, fs_hz: float, f_hz: float) -> float:
    """Phase phi of a speed omega_0 (1 + eps cos(2 pi f t + phi)), t from the record's start.

    The angle such a speed turns wobbles as eps omega_0 sin(2 pi f t + phi) / (2 pi f):
    the wobble's sinusoid at ``f_hz``, fitted by linear least squares, has that phase.
    """
    t = (edge + np.arange(phase.size)) / fs_hz
    arg = 2.0 * math.pi * f_hz * t
    (c_sin, c_cos), *_ = np.linalg.lstsq(np.column_stack([np.sin(arg), np.cos(arg)]), phase,
                                         rcond=None)
    return float(math.atan2(c_cos, c_sin))


#: Samples of the mesh-phase wobble per gear revolution kept by :func:`_few_cycle_sine_fit`
#: (the tracker passes at most 3/4 of the gear rate, so 8 per revolution lose nothing).
SINE_FIT_SAMPLES_PER_REV = 8
#: Frequency grid step of :func:`_few_cycle_sine_fit`, in bins of the wobble (before the
#: bounded scalar refinement).
SINE_FIT_GRID_BINS = 0.05


def _few_cycle_sine_fit(phase: np.ndarray, edge: int, spec: FeatureSpec, f_lo_hz: float,
                        f_hi_hz: float) -> tuple[float, float, float]:
    """The sinusoid that, with a linear trend, fits the wobble best in least squares.

    The least-squares (maximum-likelihood, in white noise) estimate of one tone beside a
    nuisance offset and trend (the four-parameter sine fit of IEEE Std 1057, plus the
    trend; Rife & Boorstyn 1974 for the frequency): over a grid of
    :data:`SINE_FIT_GRID_BINS` bins between ``f_lo_hz`` and ``f_hi_hz``, then a bounded
    scalar minimisation about the best node. Unlike the Hann peak of the detrended wobble,
    it is unbiased when the record holds only a few cycles.

    Returns
    -------
    tuple of float
        (frequency Hz, amplitude rad, phi rad): the wobble's A sin(2 pi f t + phi), t from
        the record's first sample; phi is that of the speed omega_0 (1 + eps cos(2 pi f t +
        phi)) (see :func:`_speed_phase`).
    """
    stride = max(1, int(spec.fs_hz / (SINE_FIT_SAMPLES_PER_REV * spec.gear_hz)))
    w = phase[::stride]
    t = (edge + stride * np.arange(w.size)) / spec.fs_hz
    trend = np.column_stack([np.ones_like(t), t - t.mean()])

    def solve(f_hz: float) -> tuple[float, np.ndarray]:
        arg = 2.0 * math.pi * f_hz * t
        basis = np.column_stack([trend, np.sin(arg), np.cos(arg)])
        coef, *_ = np.linalg.lstsq(basis, w, rcond=None)
        r = w - basis @ coef
        return float(r @ r), coef

    step = SINE_FIT_GRID_BINS / (t[-1] - t[0])
    grid = np.arange(f_lo_hz, f_hi_hz + 0.5 * step, step)
    j = int(np.argmin([solve(f)[0] for f in grid]))
    lo, hi = grid[max(j - 1, 0)], grid[min(j + 1, grid.size - 1)]
    f = float(scipy.optimize.minimize_scalar(lambda v: solve(v)[0], bounds=(lo, hi),
                                             method='bounded',
                                             options={'xatol': 1e-3 * step}).x)
    coef = solve(f)[1]
    return f, float(math.hypot(coef[2], coef[3])), float(math.atan2(coef[3], coef[2]))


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
    the tests, which is why the readings may differ by :data:`PM_HARMONIC_RATIO`; a
    harmonic whose deviation is beyond :data:`PM_TRACKED_DEVIATION` of the gear rate may
    read it lower still and is then set aside, if two other readings agree. Last, the
    record's most prominent mesh line must be as spread as that index makes it
    (:data:`PM_CARRIER_RATIO`, :func:`_carrier_disagreement`).
    """
    x = np.asarray(signal, dtype=np.float64).ravel()
    fm = spec.mesh_hz
    none = PhaseModulationLine(0.0, 0.0, 0, {}, False,
                               'no mesh-phase modulation line above the noise')
    try:
        k1, edge, wobble = _mesh_phase_wobble(x, spec, None)
        f, amp = _amplitude_spectrum(wobble, spec.fs_hz)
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
            _, _, amp_k = _mesh_phase_spectrum(x, spec, k)
        except DiagnosisError:
            continue
        if beta > factor * float(np.median(amp_k[ok])):  # else too noisy to see the line
            readings[k] = at_line(amp_k)
    # The median reading is the index; a speed fluctuation gives every harmonic the same
    # one, within what the tracker's pass band loses of a deep modulation. A harmonic whose
    # deviation k beta_1 f_v is beyond the band the tracker follows may read it far lower
    # (it lost the line, it did not see another one): such a reading is set aside when at
    # least two others agree. A reading too high, or too low where the tracker follows,
    # is a disagreement: an additive component disturbs the phase of one harmonic only.
    beta = float(np.median(list(readings.values())))

    def lost(k: int, b: float) -> bool:
        return (b < beta / PM_HARMONIC_RATIO
                and k * beta * f[i] > PM_TRACKED_DEVIATION * spec.gear_hz)

    kept = {k: b for k, b in readings.items() if not lost(k, b)}
    if len(kept) >= 2 and len(kept) < len(readings):
        beta = float(np.median(list(kept.values())))
    else:
        kept = readings
    reason = ''
    off = {k: b for k, b in kept.items()
           if not beta / PM_HARMONIC_RATIO <= b <= beta * PM_HARMONIC_RATIO}
    if off:
        reason = (f'the mesh-phase line at {f[i]:.2f} Hz reads beta_1 = '
                  + ', '.join(f'{b:.3g} rad from harmonic {k}' for k, b in readings.items())
                  + ': not a speed fluctuation, which moves the angle of every harmonic alike')
    # The line's frequency between the bins (quadratic interpolation of a Hann-windowed
    # peak: within a few hundredths of a bin, against up to half a bin for the bin itself).
    freq = _vertex_bin(amp, i) * df
    if not reason:
        reason = _carrier_disagreement(x, spec, beta, freq)
    checked = readings
    top = sorted(kept.items(), key=lambda kb: -kb[1])[:2]
    full = (top[0][1] if len(top) == 2 and top[0][1] <= PM_READINGS_AGREE * top[1][1]
            and 1 in dict(top) else 0.0)
    sine = ()
    if freq <= PM_FEW_CYCLES * df:  # biased either way there: the whole region is searched
        sine = _few_cycle_sine_fit(wobble, edge, spec, 0.2, (PM_FEW_CYCLES + 1.0) * df)
    return PhaseModulationLine(freq, beta, k1, checked, not reason, reason,
                               _speed_phase(wobble, edge, spec.fs_hz, freq), full, sine)


def _carrier_disagreement(x: np.ndarray, spec: FeatureSpec, beta_1: float, f_v: float
                          ) -> str:
    """Why the strongest mesh line contradicts a speed fluctuation of index ``beta_1``.

    A speed fluctuation moves every shaft-locked line: harmonic k is phase-modulated with
    index b = k beta_1, and keeps J0(b)^2 of its power in its carrier, the rest in
    sidebands k f_m +- n f_v within Carson's band (b + 1) f_v. Content that only buries the
    weak harmonics the tracker reads (a bearing defect, whose jittered impulses wander like
    a speed of their own) leaves the strongest line sharp. Measured on the record's most
    prominent harmonic (the least disturbed by additive content): the power within
    +-2.5 record bins of the line (the carrier, Hann main lobe) and within
    max((b + 2) f_v, 3/4 f_gear) (at most half the mesh spacing). '' when consistent.
    """
    mag, df, k, gear_hz = _prominent_mesh_line(x, spec)
    power = mag * mag
    b = k * beta_1
    expected = 1.0 - float(scipy.special.j0(b)) ** 2
    centre = int(round(k * _teeth_gear(spec) * gear_hz / df))
    half = int(min(max((b + 2.0) * f_v, 0.75 * spec.gear_hz), 0.5 * spec.mesh_hz) / df)
    main_lobe = int(round(2.5 * spec.fs_hz / x.size / df))
    band = float(np.sum(power[max(centre - half, 0):centre + half + 1]))
    carrier = float(np.sum(power[max(centre - main_lobe, 0):centre + main_lobe + 1]))
    outside = 1.0 - carrier / band if band > 0 else 0.0
    if outside >= PM_CARRIER_RATIO * expected:
        return ''
    return (f'the mesh-phase line at {f_v:.2f} Hz (beta_1 = {beta_1:.3g} rad) would leave '
            f'{100 * expected:.0f} % of mesh harmonic {k}, the most prominent line, outside '
            f'its carrier; the record has {100 * outside:.1f} %: the tracked harmonics are '
            'buried under other content, the shafts do not fluctuate')


#: Smallest excess of the record's non-synchronous power fraction over the model's, as a
#: fraction of the model's, that counts as more non-synchronous content (20 %).
NONSYNC_EXCESS_MIN = 0.2
#: Smallest non-synchronous excess, re the record's power, whose shape is judged (-30 dB):
#: below it the kurtosis is that of the model's own residual and of numerical error.
NONSYNC_MIN_POWER = 1e-3
#: Largest |kurtosis - 3| of the excess non-synchronous content that is still Gaussian.
NONSYNC_KURTOSIS_TOL = 0.5
#: Fewest hunting periods the record must hold for its synchronous average.
NONSYNC_MIN_PERIODS = 4


#: How the report names non-Gaussian content beyond the model that is not locked to the
#: shafts: impulsive (a bearing defect, impacts), and a discrete line (interference).
IMPULSIVE_CONTENT = 'impulsive content not locked to the shafts'
NONSYNCHRONOUS_LINE = 'a line not locked to the shafts'


@dataclass(frozen=True)
class NonSynchronousExcess:
    """What the record holds beyond the model that is not locked to the shafts.

    Every effect of the library but the noise floor and the speed fluctuation is periodic
    with the tooth-meshing (hunting) period, so the synchronous average over that period
    (Braun 1975; McFadden 1987) keeps it, and the non-synchronous residual x - TSA(x) is
    the measurement noise alone: Gaussian, whatever its colour (a linear transfer path keeps
    it Gaussian). Its fourth cumulant c4 = m4 - 3 m2^2 adds over independent parts, so the
    kurtosis of the record's residual beyond the model's is
    3 + (c4_rec - c4_mod) / (m2_rec - m2_mod)^2, powers taken re each record's own power
    (scale-free). A kurtosis above 3 is impulsive content not locked to the shafts (a
    bearing defect, impacts), below 3 tonal content (an interference line): neither is an
    additive Gaussian noise floor.

    Attributes
    ----------
    kind : {'none', 'weak', 'gaussian', 'impulsive', 'tonal', 'unknown'}
        ``none``: the record has no more non-synchronous power than the model
        (:data:`NONSYNC_EXCESS_MIN`); ``weak``: more, but less than
        :data:`NONSYNC_MIN_POWER` of the record's power; ``unknown``: fewer than
        :data:`NONSYNC_MIN_PERIODS` hunting periods.
    power_fraction, model_fraction : float
        Non-synchronous power re the record's power, of the record and of the model.
    kurtosis : float
        Kurtosis of the excess (NaN unless there is an excess).
    line_hz : float
        Strongest line of the record's residual spectrum, Hz (tonal content), else 0.
    kurtosis_se : float
        Standard error of the record residual's kurtosis, from its spread over the periods
        (NaN unless there is an excess).
    multiple : int
        Hunting periods per averaged period.
    """

    kind: str
    power_fraction: float
    model_fraction: float
    kurtosis: float
    line_hz: float
    kurtosis_se: float = math.nan
    multiple: int = 1

    @property
    def z(self) -> float:
        """(kurtosis - 3) in standard errors: how far from Gaussian."""
        return (self.kurtosis - 3.0) / self.kurtosis_se if self.kurtosis_se > 0 else math.nan

    @property
    def where(self) -> str:
        """One phrase for the report."""
        if self.kind == 'impulsive':
            return (f'{IMPULSIVE_CONTENT} (kurtosis {self.kurtosis:.1f} '
                    f'of the non-synchronous excess, {100 * self.power_fraction:.0f} % of the '
                    'power; a bearing defect or impacts)')
        if self.kind == 'tonal':
            return (f'{NONSYNCHRONOUS_LINE} at {self.line_hz:.1f} Hz (kurtosis '
                    f'{self.kurtosis:.1f} of the non-synchronous excess, '
                    f'{100 * self.power_fraction:.0f} % of the power)')
        return self.kind


def _padded_length(n_samples: int) -> int:
    """FFT length of :func:`_padded_spectrum` for a record of ``n_samples``."""
    return scipy.fft.next_fast_len(4 * n_samples)


def _padded_spectrum(x: np.ndarray) -> tuple[np.ndarray, int]:
    """Hann-windowed magnitude spectrum zero-padded 4x, and its FFT length."""
    n_fft = _padded_length(x.size)
    return np.abs(scipy.fft.rfft((x - x.mean()) * np.hanning(x.size), n_fft)), n_fft


def _parabolic_offset(left: np.ndarray, peak: np.ndarray, right: np.ndarray) -> np.ndarray:
    """Offset of a peak from its bin, bins: the vertex of the parabola through three logs.

    0 where the three do not curve down; within +-0.5, which a bin that is a local maximum
    always gives: the largest bin of a searched range at its edge, below a neighbour outside
    it, is no peak of its own, and its vertex would lie bins away (a line at 0.75 Hz,
    leaking into the first bin searched, 1.09 Hz, was read at -0.003 Hz).
    """
    curv = left - 2.0 * peak + right
    offset = np.where(curv < 0, 0.5 * (left - right) / np.where(curv < 0, curv, -1.0), 0.0)
    return np.clip(offset, -0.5, 0.5)


def _peak_hz(mag: np.ndarray, df: float, lo_hz: float, hi_hz: float) -> float:
    """Frequency of the largest bin in [lo, hi] Hz, refined by a parabola.

    The parabola goes through the log magnitudes of the bin and its neighbours.
    """
    lo = max(int(lo_hz / df), 1)
    i = lo + int(np.argmax(mag[lo:int(hi_hz / df) + 1]))
    return _vertex_bin(mag, i) * df


def _vertex_bin(mag: np.ndarray, i: int) -> float:
    """Position of the peak at bin ``i``, bins, refined between the bins.

    The vertex of the parabola through the log magnitudes of it and its neighbours
    (:func:`_parabolic_offset`).
    """
    a, b, c = np.log(np.maximum(mag[i - 1:i + 2], 1e-300))
    return i + float(_parabolic_offset(a, b, c))


def _prominent_mesh_line(x: np.ndarray, spec: FeatureSpec
                         ) -> tuple[np.ndarray, float, int, float]:
    """The record's most prominent mesh harmonic, and its mean gear rate from that line.

    Zero-padded (4x) Hann spectrum (:func:`_padded_spectrum`); the harmonic k with the
    largest :func:`~gear_diag_node.dsp.angle.mesh_harmonic_prominence`; the largest bin
    within a quarter of the gear rate of k f_m, refined by a parabola through the log
    magnitudes of it and its neighbours, gives the gear rate (k f_m = k z_g f_g).

    Returns
    -------
    tuple
        ``(magnitude spectrum, its bin width in Hz, k, gear rate in Hz)``.
    """
    mag, n_fft = _padded_spectrum(x)
    df = spec.fs_hz / n_fft
    ratio = mesh_harmonic_prominence(mag, spec.fs_hz, n_fft, spec.mesh_hz, spec.gear_hz,
                                     max_frequency_hz=0.45 * spec.fs_hz)
    k = int(np.argmax(ratio)) + 1
    quarter = 0.25 * spec.gear_hz
    f = _peak_hz(mag, df, k * spec.mesh_hz - quarter, k * spec.mesh_hz + quarter)
    return mag, df, k, f / (k * _teeth_gear(spec))


def _mean_gear_hz(x: np.ndarray, spec: FeatureSpec) -> float:
    """The record's mean gear rate, Hz, from the peak of its most prominent mesh line."""
    return _prominent_mesh_line(x, spec)[3]


#: Upsampling of the band-limited resampling to and from the period grid.
_RESAMPLE_UP = 4
#: Multiples of the hunting period averaged over: a nonlinear response (contact loss) can
#: repeat only every 2 or 3 hunting periods and is still locked to the shafts.
NONSYNC_PERIOD_MULTIPLES = (1, 2, 3)


def spline_reader(upsampled: np.ndarray, up: int, degree: int
                  ) -> Callable[[np.ndarray], np.ndarray]:
    """A function reading a record at fractional sample positions from its upsampled copy.

    A spline of ``degree`` through ``upsampled`` (the record upsampled by ``up``); positions
    are in samples of the record and are clipped to it.
    """
    spline = scipy.interpolate.make_interp_spline(np.arange(upsampled.size) / up, upsampled,
                                                  k=degree)
    last = (upsampled.size - 1) / up

    def read(positions: np.ndarray) -> np.ndarray:
        return spline(np.clip(positions, 0.0, last))
    return read


def band_limited_reader(x: np.ndarray, up: int) -> Callable[[np.ndarray], np.ndarray]:
    """A function reading ``x`` at fractional sample positions, band-limited.

    Polyphase upsampling by ``up`` (``scipy.signal.resample_poly``), then a cubic spline
    through the upsampled samples (:func:`spline_reader`). A cubic spline at the original
    rate is 22 dB under the signal for content up to 0.4 fs; upsampling by 2 puts the error
    53 dB under it, by 4 59 dB (the polyphase filter's edge). Positions outside the record
    are clipped.
    """
    xu = scipy.signal.resample_poly(np.asarray(x, dtype=np.float64), up, 1) if up > 1 else x
    return spline_reader(xu, up, 3)


class _PeriodGrid:
    """A record read on grids of whole samples per (multiple of the) hunting period.

    The period (samples) is the record's own (:func:`_mean_gear_hz`; a constant speed error
    would smear an average). Band-limited resampling at exactly ``per`` samples per period:
    polyphase upsampling once, then a cubic spline (a whole-record FFT resample would put the
    cut's rounding, a fraction of a sample, into every period and smear the average by up to
    0.3 sample).
    """

    def __init__(self, x: np.ndarray, spec: FeatureSpec) -> None:
        zp, zg = spec.teeth_pinion, _teeth_gear(spec)
        self.n = x.size
        self.hunting = spec.fs_hz * (zp // math.gcd(zp, zg)) / _mean_gear_hz(x, spec)
        self._read = band_limited_reader(x, _RESAMPLE_UP)

    def periods(self, multiple: int) -> int:
        return int(self.n // (multiple * self.hunting))

    def grid(self, multiple: int) -> np.ndarray:
        """``(periods, per)`` samples of whole periods of ``multiple`` hunting periods."""
        period = multiple * self.hunting
        per = int(round(period))
        k = self.periods(multiple)
        return self._read(np.arange(k * per) * (period / per)).reshape(k, per)

    def residual(self, multiple: int) -> np.ndarray:
        """The grid minus its synchronous average, re the grid's RMS (unbiased)."""
        y = self.grid(multiple)
        k = y.shape[0]
        return (y - y.mean(axis=0)) * math.sqrt(k / (k - 1)) / max(float(np.std(y)), 1e-300)


def nonsynchronous_excess(record: np.ndarray, model: np.ndarray, spec: FeatureSpec
                          ) -> NonSynchronousExcess:
    """Test the record's non-synchronous content beyond the model's for Gaussianity.

    The average is taken over each multiple of the hunting period in
    :data:`NONSYNC_PERIOD_MULTIPLES` that leaves :data:`NONSYNC_MIN_PERIODS` periods in both
    records; the one that leaves the record least non-synchronous power is used. See
    :class:`NonSynchronousExcess`.
    """
    gr = _PeriodGrid(np.asarray(record, dtype=np.float64).ravel(), spec)
    gm = _PeriodGrid(np.asarray(model, dtype=np.float64).ravel(), spec)
    usable = [k for k in NONSYNC_PERIOD_MULTIPLES
              if min(gr.periods(k), gm.periods(k)) >= NONSYNC_MIN_PERIODS]
    if not usable:
        return NonSynchronousExcess('unknown', math.nan, math.nan, math.nan, 0.0)

    def moments(r: np.ndarray) -> tuple[float, float]:
        c = r.ravel() - r.mean()
        m2 = float(np.mean(c * c))
        return m2, float(np.mean(c ** 4)) - 3.0 * m2 * m2

    residuals = {k: gr.residual(k) for k in usable}
    multiple = min(usable, key=lambda k: moments(residuals[k])[0])
    rr = residuals[multiple]
    (v_r, c4_r), (v_m, c4_m) = moments(rr), moments(gm.residual(multiple))
    if v_r <= v_m * (1.0 + NONSYNC_EXCESS_MIN):
        return NonSynchronousExcess('none', v_r, v_m, math.nan, 0.0, multiple=multiple)
    if v_r - v_m < NONSYNC_MIN_POWER:
        return NonSynchronousExcess('weak', v_r, v_m, math.nan, 0.0, multiple=multiple)
    kurt = 3.0 + (c4_r - c4_m) / (v_r - v_m) ** 2
    if abs(kurt - 3.0) <= NONSYNC_KURTOSIS_TOL:
        kind = 'gaussian'
    else:
        kind = 'impulsive' if kurt > 3.0 else 'tonal'
    line = 0.0
    if kind == 'tonal':
        flat = rr.ravel()
        mag = np.abs(np.fft.rfft(flat * np.hanning(flat.size)))
        # The residual is resampled to whole samples per period: its rate is fs to 1/period.
        line = float(np.argmax(mag[1:]) + 1) * spec.fs_hz / flat.size
    # Standard error of the kurtosis from its spread over the periods (the residual is
    # coloured, so 24 / N of independent samples would understate it).
    per_period = [kurtosis(b) for b in rr]
    se = float(np.std(per_period, ddof=1)) / math.sqrt(rr.shape[0])
    return NonSynchronousExcess(kind, v_r, v_m, float(kurt), line, float(se), multiple)


#: Most non-synchronous lines removed from a record before it is compared.
MAX_REMOVED_LINES = 4


#: Gauss-Newton steps of :func:`_fitted_sinusoid`'s frequency.
SINE_FIT_STEPS = 6


def _fitted_sinusoid(x: np.ndarray, t: np.ndarray, f_hz: float) -> tuple[float, np.ndarray]:
    """The sinusoid in ``x`` near ``f_hz``: its frequency, Hz, and its samples.

    The four-parameter sine fit of IEEE Std 1057 (amplitudes of the cosine and the sine and
    the frequency by Gauss-Newton from the start, linearised in the frequency; the record's
    mean was already removed where it matters), each least-squares problem weighted by a
    Hann window. Unweighted, the fit takes in the leakage of the machine's own lines a few
    tens of bins away, whose rectangular-window sidelobes fall only as 1 / distance: on a
    noise-free 2.2 s record with a line at 521.6 Hz the subtraction left 7e-3 m/s^2 RMS,
    three times what the machine has in the 400-523 Hz band, and a transfer path was fitted
    to it (model-gap study case 195). The Hann window's sidelobes fall as 1 / distance^3
    (Harris 1978, "On the use of windows for harmonic analysis with the discrete Fourier
    transform", Proc. IEEE 66), and the same line leaves 6e-10. A frequency that leaves the
    record bin around the start is not followed: the start is kept.
    """
    w = np.hanning(x.size)
    wx = w * x
    start = omega = 2.0 * math.pi * f_hz
    bin_rad = 2.0 * math.pi / max(float(t[-1] - t[0]), 1e-300)  # one bin of the record
    for _ in range(SINE_FIT_STEPS):
        c, s = np.cos(omega * t), np.sin(omega * t)
        a, b = np.linalg.lstsq(np.stack([c, s], axis=1) * w[:, np.newaxis], wx, rcond=None)[0]
        slope = t * (b * c - a * s)  # d/d omega of a cos + b sin
        step = np.linalg.lstsq(np.stack([c, s, slope], axis=1) * w[:, np.newaxis], wx,
                               rcond=None)[0][2]
        omega += step
        if not abs(omega - start) <= bin_rad:
            omega = start  # wandered off (a line in the noise): the spectral peak's frequency
            break
        if abs(step) <= 1e-12 * omega:
            break
    basis = np.stack([np.cos(omega * t), np.sin(omega * t)], axis=1)
    coef = np.linalg.lstsq(basis * w[:, np.newaxis], wx, rcond=None)[0]
    return omega / (2.0 * math.pi), basis @ coef


#: Probability that noise alone puts a line anywhere in the searched spectrum of
#: :func:`off_grid_lines` (Bonferroni over the record's bins, as :data:`PM_LINE_ALPHA`).
OFF_GRID_ALPHA = 1e-3
#: Half-width of the running median that is the local floor of :func:`off_grid_lines`,
#: record bins (a line, its Hann main lobe of +-2 bins and a few neighbours do not move it).
OFF_GRID_FLOOR_BINS = 32
#: Distance from the shaft-locked grid, in standard errors of the line's frequency and the
#: grid's, beyond which a line is not the machine's.
OFF_GRID_Z = 8.0
#: Smallest distance from the grid, record bins, whatever the standard errors: the bias of
#: a peak read from a 4x zero-padded Hann spectrum, and of the sine fit next to the
#: machine's own lines, stays below it.
OFF_GRID_MIN_BINS = 0.02
#: Lines whose distances from the grid agree within this many standard errors (and
#: :data:`OFF_GRID_MIN_BINS`), the weaker within :data:`FAMILY_RANGE_DB` of the stronger,
#: are one family (:func:`off_grid_lines`).
FAMILY_Z = 8.0
FAMILY_RANGE_DB = 20.0
#: A Hann window's first sidelobe is 31.5 dB under its main lobe (Harris 1978): a peak less
#: than this many dB under a stronger one within :data:`_SIDELOBE_REACH_BINS` is not a line.
HANN_SIDELOBE_MARGIN_DB = 26.0
_SIDELOBE_REACH_BINS = 8
#: Fraction of the power within +-2 record bins of its peak that a line's fitted sinusoid
#: must take out: a discrete line, not the smeared peak of a line whose speed wanders.
LINE_PURITY = 0.9


def _spectral_peaks(x: np.ndarray, fs_hz: float, mag: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lines of ``x`` above its local noise floor: frequencies (Hz), powers re the floor, powers.

    A bin of a Gaussian floor's Hann periodogram re its local mean is exponential, and the
    local mean is the running median (:data:`OFF_GRID_FLOOR_BINS`) / ln 2, so a peak is a
    line when it exceeds ln(M / alpha) times it, M the record's bins
    (:data:`OFF_GRID_ALPHA`), is the largest bin within the Hann main lobe (+-2 bins),
    stands :data:`HANN_SIDELOBE_MARGIN_DB` above the sidelobes of every stronger peak near
    it, and lies within the :data:`DYNAMIC_RANGE_DB` of the mean PSD. Its frequency is the
    parabola through the log powers of the peak bin and its neighbours (4x zero-padded).
    ``mag``: :func:`_padded_spectrum` of ``x`` when already computed.
    """
    if mag is None:
        mag, n_fft = _padded_spectrum(x)
    else:
        n_fft = _padded_length(x.size)
    power = mag * mag
    pad = n_fft / x.size
    floor = scipy.ndimage.median_filter(
        power, size=2 * int(OFF_GRID_FLOOR_BINS * pad) + 1, mode='nearest') / math.log(2.0)
    lobe = scipy.ndimage.maximum_filter1d(power, 2 * int(round(2 * pad)) + 1)
    reach = scipy.ndimage.maximum_filter1d(power, 2 * int(_SIDELOBE_REACH_BINS * pad) + 1)
    threshold = math.log((x.size // 2) / OFF_GRID_ALPHA)
    i = np.arange(1, power.size - 1)
    keep = ((power[i] >= lobe[i]) & (power[i] > power[i - 1])
            & (power[i] > threshold * floor[i])
            & (power[i] > reach[i] * 10.0 ** (-HANN_SIDELOBE_MARGIN_DB / 10.0))
            & (power[i] > float(np.mean(power)) * 10.0 ** (-DYNAMIC_RANGE_DB / 10.0)))
    j = i[keep]
    shift = _parabolic_offset(*(np.log(power[j + s]) for s in (-1, 0, 1)))
    return (j + shift) * (fs_hz / n_fft), power[j] / floor[j], power[j]


def _frequency_se(ratio: np.ndarray | float, bin_hz: float) -> np.ndarray | float:
    """Standard error, Hz, of a line's frequency read R times above the floor.

    0.5 / sqrt(R) record bins, plus 10 % for the Hann window's loss: the Cramer-Rao bound
    of a sinusoid's frequency in white noise (Rife & Boorstyn 1974, "Single-tone parameter
    estimation from discrete-time observations", IEEE Trans. Inf. Theory 20: var f =
    12 fs^2 / ((2 pi)^2 eta N^3) for a per-sample SNR eta), with R = eta N / 3 for a Hann
    periodogram's peak.
    """
    return 0.55 / np.sqrt(ratio) * bin_hz


def off_grid_lines(record: np.ndarray, model: np.ndarray, spec: FeatureSpec, multiple: int = 1
                   ) -> list[dict[str, float]]:
    """Discrete lines of the record off the shaft-locked grid: interference, not the machine.

    Every effect of the library but the noise floor and the speed fluctuation is periodic
    with ``multiple`` hunting periods, so its lines lie on the grid of multiples of the
    hunting rate / ``multiple``. A line that the synchronous average of
    :func:`nonsynchronous_excess` mostly keeps (within a record bin of the grid: its phase
    turns by less than a cycle over the record) still betrays itself by its frequency,
    which a strong line gives far more precisely than a bin: the grid is the record's own
    (its most prominent mesh line, fitted by :func:`_fitted_sinusoid`), and a line is off it
    when the distance exceeds :data:`OFF_GRID_Z` standard errors of both
    (:func:`_frequency_se`) and :data:`OFF_GRID_MIN_BINS`. Not an interference line:

    - lines whose distance from the grid, sign aside, another off-grid line at most
      :data:`FAMILY_RANGE_DB` weaker shares (:data:`FAMILY_Z`): the sidebands of a
      modulation (a speed fluctuation puts c +- n f_v about every carrier c of the grid)
      and the aliases fs - k f_m of the machine's lines come in such families, a line and
      its harmonics do not;
    - lines the model has too (a peak of the model's spectrum at the same frequency, to
      :data:`FAMILY_Z` standard errors: its own aliases);
    - peaks that their fitted sinusoid does not take out (:data:`LINE_PURITY`): a smeared
      line whose speed wanders;
    - lines under :data:`NONSYNC_MIN_POWER` of the record's power (too weak to judge, as a
      non-synchronous excess), below the slowest shaft's rate (drift, as far as a record of
      a few seconds can tell) or above 0.45 fs (the features' upper edge).

    Returns
    -------
    list of dict
        ``freq_hz`` (the sine fit's), ``rms_re_record``, ``offset_hz`` (signed distance from
        the nearest grid frequency), ``grid_hz`` (the grid's spacing), ``z`` (the distance
        in standard errors) and ``line`` (the fitted samples), strongest first.
    """
    x = np.asarray(record, dtype=np.float64).ravel()
    fs = spec.fs_hz
    bin_hz = fs / x.size
    t = np.arange(x.size) / fs
    # The grid from the record's strongest mesh line above its floor (harmonic k), fitted;
    # its standard error from its own peak, and that of grid frequency f in proportion to f.
    # The mesh rate to look for it at is the most prominent mesh line's (the nominal rate
    # may be off by more than a bin at the high harmonics).
    mag, _, k, gear_hz = _prominent_mesh_line(x, spec)
    freqs, ratios, powers = _spectral_peaks(x, fs, mag)
    zp, zg = spec.teeth_pinion, _teeth_gear(spec)
    mesh_hz = _fitted_sinusoid(x, t, k * zg * gear_hz)[0] / k
    harmonic = np.round(freqs / mesh_hz)
    at_mesh = (harmonic >= 1) & (np.abs(freqs - harmonic * mesh_hz) < 2.0 * bin_hz)
    carrier_se = bin_hz
    if at_mesh.any():
        strongest = np.flatnonzero(at_mesh)[int(np.argmax(ratios[at_mesh]))]
        k = int(harmonic[strongest])
        mesh_hz = _fitted_sinusoid(x, t, float(freqs[strongest]))[0] / k
        carrier_se = float(_frequency_se(ratios[strongest], bin_hz))
    carrier_hz = k * mesh_hz
    grid_hz = carrier_hz / (k * zp * zg // math.gcd(zp, zg)) / multiple
    offsets = freqs - np.round(freqs / grid_hz) * grid_hz
    ses = np.hypot(_frequency_se(ratios, bin_hz), freqs * carrier_se / carrier_hz)
    searched = (freqs >= min(spec.pinion_hz, spec.gear_hz)) & (freqs <= 0.45 * fs)
    off = np.flatnonzero(searched & (np.abs(offsets) > np.maximum(OFF_GRID_Z * ses,
                                                                  OFF_GRID_MIN_BINS * bin_hz)))
    own, own_ratios, _ = _spectral_peaks(np.asarray(model, dtype=np.float64).ravel(), fs)
    own_ses = _frequency_se(own_ratios, bin_hz)
    hann = np.hanning(x.size)
    bin_freqs = np.fft.rfftfreq(x.size, 1.0 / fs)
    spectrum = np.abs(np.fft.rfft(x * hann)) ** 2
    rms = max(float(np.std(x)), 1e-300)
    lines = []
    for n, i in enumerate(off):
        others = np.delete(off, n)
        family = (np.abs(np.abs(offsets[others]) - abs(offsets[i])) <= (
            FAMILY_Z * np.hypot(ses[others], ses[i]) + OFF_GRID_MIN_BINS * bin_hz)) & (
            powers[others] >= powers[i] * 10.0 ** (-FAMILY_RANGE_DB / 10.0))
        modelled = np.abs(own - freqs[i]) <= (FAMILY_Z * np.hypot(own_ses, ses[i])
                                               + OFF_GRID_MIN_BINS * bin_hz)
        if family.any() or modelled.any():
            continue
        f, line = _fitted_sinusoid(x, t, float(freqs[i]))
        if float(np.var(line)) < NONSYNC_MIN_POWER * rms * rms:
            continue
        offset = f - round(f / grid_hz) * grid_hz
        if not abs(offset) > max(OFF_GRID_Z * ses[i], OFF_GRID_MIN_BINS * bin_hz):
            continue
        near = np.abs(bin_freqs - f) <= 2.0 * bin_hz
        left = np.abs(np.fft.rfft((x - line) * hann)[near]) ** 2
        if float(left.sum()) > (1.0 - LINE_PURITY) * float(spectrum[near].sum()):
            continue  # not a discrete line: its sinusoid does not take it out
        lines.append({'freq_hz': float(f), 'rms_re_record': float(np.std(line)) / rms,
                      'offset_hz': float(offset), 'grid_hz': float(grid_hz),
                      'z': float(abs(offset) / ses[i]), 'line': line})
    lines.sort(key=lambda ln: -ln['rms_re_record'])
    return lines


def remove_nonsynchronous_lines(record: np.ndarray, model: np.ndarray, spec: FeatureSpec, *,
                                pm_line: PhaseModulationLine | None = None
                                ) -> tuple[np.ndarray, list[dict[str, float | str]],
                                           NonSynchronousExcess]:
    """Subtract the discrete lines of the record that are not locked to the shafts.

    Two tests, at most :data:`MAX_REMOVED_LINES` lines in all, each line fitted with its
    frequency (:func:`_fitted_sinusoid`) and subtracted (discrete-frequency removal):

    1. ``off_grid``: the lines :func:`off_grid_lines` finds off the shaft-locked grid, unless
       the mesh phase holds a speed-like line (:func:`phase_modulation_line`: the lines then
       have no fixed grid, and a speed fluctuation's sidebands are that effect's). This
       finds a line that the synchronous average mostly keeps, within a record bin of a
       multiple of the hunting rate, which the second test misreads: the residual of such a
       line is small and swells towards the record's ends (its phase drifts from period to
       period), and its kurtosis came out near 3 or above it (model-gap study cases 193,
       207: 2.7 and 3.5; 197: impulsive). A bearing defect's lines, smeared by the rollers'
       slip, are no discrete lines (:data:`LINE_PURITY`).
    2. ``kurtosis``: while :func:`nonsynchronous_excess` calls the excess tonal, the
       strongest line of its residual, refined on the record (4x zero-padded Hann
       spectrum, parabola through the log magnitudes). A line on the synchronous grid is
       the machine's: it is not in the residual, so it is not removed (unless it lies
       within two bins of a non-synchronous one).

    ``pm_line``: :func:`phase_modulation_line` of ``record`` when already computed.

    Returns
    -------
    cleaned : numpy.ndarray
        The record without the lines.
    lines : list of dict
        Each removed line's ``freq_hz``, ``rms_re_record``, ``test`` (``off_grid`` or
        ``kurtosis``) and ``z``: its distance from the grid in standard errors of the
        frequencies (``off_grid``, which also gives ``offset_hz`` and ``grid_hz``,
        :func:`off_grid_lines`), or how far from Gaussian the excess was before
        (``kurtosis``, :attr:`NonSynchronousExcess.z`).
    excess : NonSynchronousExcess
        The excess of the cleaned record over ``model``.
    """
    x = np.asarray(record, dtype=np.float64).ravel().copy()
    rms = max(float(np.std(x)), 1e-300)
    t = np.arange(x.size) / spec.fs_hz
    lines: list[dict[str, float | str]] = []
    e = nonsynchronous_excess(x, model, spec)
    if pm_line is None:
        pm_line = phase_modulation_line(x, spec)
    if not pm_line.speed_like:
        for ln in off_grid_lines(x, model, spec, e.multiple)[:MAX_REMOVED_LINES]:
            x -= ln.pop('line')
            lines.append({**ln, 'test': 'off_grid'})
        if lines:
            e = nonsynchronous_excess(x, model, spec)
    while e.kind == 'tonal' and len(lines) < MAX_REMOVED_LINES:
        mag, n_fft = _padded_spectrum(x)
        df = spec.fs_hz / n_fft
        bins = 2.0 * spec.fs_hz / x.size  # two bins of the record's own spectrum
        f, line = _fitted_sinusoid(x, t, _peak_hz(mag, df, e.line_hz - bins, e.line_hz + bins))
        x -= line
        lines.append({'freq_hz': float(f), 'rms_re_record': float(np.std(line)) / rms,
                      'z': float(e.z), 'test': 'kurtosis'})
        e = nonsynchronous_excess(x, model, spec)
    return x, lines, e


#: A ``line`` or ``sb`` feature is not compared when the record's non-synchronous content
#: beyond the model's moves it by more than this many of its noise units
#: (:func:`line_view_contamination`): the gap the workflow calls at the noise of the
#: features (2), so what is kept cannot by itself lift the gap beyond it. (The estimate is
#: about as noisy as the feature: on the model's own output, other seeds and gains, at most
#: 1 of the 24 features reads above 2 units at 1500 and 4500 rpm, tests/gear_model_gap/
#: test_nonsynchronous.py.)
CONTAMINATION_Z = 2.0


def _nonsynchronous_psd(x: np.ndarray, spec: FeatureSpec, multiple: int
                        ) -> tuple[np.ndarray, float]:
    """Mean Hann-segment PSD of ``x - TSA(x)`` (unit^2 / Hz) and its bin width, Hz.

    The synchronous average is over ``multiple`` hunting periods at the record's own mean
    speed (:class:`_PeriodGrid`), the residual scaled by sqrt(k / (k - 1)) for the k periods
    (unbiased), and its PSD estimated on segments of the features' length.
    """
    grid = _PeriodGrid(np.asarray(x, dtype=np.float64).ravel(), spec)
    y = grid.grid(multiple)
    k = y.shape[0]
    residual = ((y - y.mean(axis=0)) * math.sqrt(k / (k - 1))).ravel()
    fs_grid = spec.fs_hz * y.shape[1] / (multiple * grid.hunting)
    seg_len = min(_segment_length(spec), residual.size)
    _, psd = scipy.signal.welch(residual, fs=fs_grid, window='hann', nperseg=seg_len,
                                noverlap=0, detrend='constant', scaling='density')
    return psd, fs_grid / seg_len


def line_view_contamination(record: np.ndarray, model: np.ndarray, spec: FeatureSpec,
                            measured: FeatureSet, modelled: FeatureSet, multiple: int
                            ) -> np.ndarray:
    """How far the record's non-synchronous excess moves each ``line`` and ``sb`` feature, dB.

    The line views measure power in the few bins at a mesh line or at a shaft sideband of it.
    Content not locked to the shafts (the impulses of a bearing defect, whose harmonics and
    jitter-smeared floor fall anywhere) adds its own power there, and no effect of the
    library makes it. Each feature's power and reference are split into the synchronous
    part and the non-synchronous residual x - TSA(x) (Braun 1975; McFadden 1987, over the
    hunting period): the record's residual is replaced by the model's (mapped to the
    record's scale by the power of all mesh lines), and the feature's power and reference
    are recomputed. Returned is the largest change, in dB, of the feature, of its power or
    of its reference (a feature whose power and reference both carry the residual measures
    the residual, even where their ratio happens to stay); 0 for the other views.

    Parameters
    ----------
    record, model : numpy.ndarray
        The record (interference lines already removed) and the model's simulated record.
    spec : FeatureSpec
        Rig frequencies and segment length.
    measured, modelled : FeatureSet
        Their features (:func:`compute_features`).
    multiple : int
        Hunting periods per averaged period (:attr:`NonSynchronousExcess.multiple`).

    Returns
    -------
    numpy.ndarray
        One shift per feature of ``measured.names``, dB (>= 0).
    """
    df = float(measured.freq_hz[1])
    rec = _line_view_terms(measured.psd, df, spec)
    mod = _line_view_terms(modelled.psd, float(modelled.freq_hz[1]), spec)
    rec_ns = _line_view_terms(*_nonsynchronous_psd(record, spec, multiple), spec)
    mod_ns = _line_view_terms(*_nonsynchronous_psd(model, spec, multiple), spec)
    scale = float(rec[1][0]) / max(float(mod[1][0]), 1e-300)  # all mesh lines

    def shift(i: int) -> np.ndarray:
        # dB by which the record's term drops when its non-synchronous part is replaced by
        # the model's (at most 30: beyond, the term is the residual's anyway).
        kept = np.maximum(rec[i] - rec_ns[i] + scale * mod_ns[i], 1e-3 * rec[i])
        return 10.0 * np.log10(rec[i] / kept)

    # A feature is a ratio: its power or its reference may each be taken over (a weak mesh
    # line is, and then its sidebands' ratio to it measures the residual on both sides).
    shifts = {view: np.maximum(np.abs(shift(i) - shift(i + 1)),
                               np.maximum(np.abs(shift(i)), np.abs(shift(i + 1))))
              for view, i in (('line', 0), ('sb', 2))}
    out = np.zeros(len(measured.names))
    for view, values in shifts.items():
        idx = [i for i, n in enumerate(measured.names) if n.split('_')[0] == view]
        out[idx] = values
    return out
