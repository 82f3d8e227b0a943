"""Shaft speeds and harmonic families of the envelope spectrum.

A fault on a pinion tooth hits once per pinion revolution, so its envelope spectrum is a family
of lines at ``k * f_pinion``; a fault on the gear gives ``k * f_gear``, a bearing defect
``k * order * f_shaft`` with the bearing's characteristic order (BPFO, BPFI, BSF, FTF). The
fault frequency is the fundamental of the family that matches, never the mesh frequency: the
mesh ``f_m = z_p f_pinion = z_g f_gear`` is a harmonic of both shaft rates, so lines at mesh
multiples are left out of every shaft family's score.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from gear_diag_node.dsp.envelope import EnvelopeSpectrum, hann
from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.stats import median

__all__ = [
    'DEFAULT_FAMILIES',
    'FamilyAnalysis',
    'FamilyMatch',
    'FaultFamily',
    'Shaft',
    'ShaftSpeeds',
    'estimate_speeds_from_mesh',
    'match_families',
    'parse_family',
    'speeds_from_rpm',
]

Shaft = Literal['pinion', 'gear']
_FAMILY_RE = re.compile(r'^\s*([A-Za-z_][\w\-]*)\s*=\s*([0-9.eE+\-]+)\s*(?:@\s*(\w+))?\s*$')


@dataclass(frozen=True)
class FaultFamily:
    """A named family of envelope-spectrum lines at multiples of ``order * f_shaft``.

    Attributes
    ----------
    name : str
        Name reported when it matches (``'pinion'``, ``'gear'``, ``'BPFO'``...).
    order : float
        Fundamental as a multiple of the shaft rate (1.0 for a tooth fault; e.g. 3.57 for a
        bearing's BPFO).
    shaft : {'pinion', 'gear'}
        The shaft whose rate ``order`` multiplies, and the one reported as faulty.

    """

    name: str
    order: float
    shaft: Shaft = 'pinion'

    def __post_init__(self) -> None:
        if not self.name or not re.match(r'^[A-Za-z_][\w\-]*$', self.name):
            msg = f'family name={self.name!r} must be an identifier (letters, digits, _ or -)'
            raise DiagnosisError(msg)
        if not (self.order > 0 and math.isfinite(self.order)):
            msg = f'family {self.name!r}: order={self.order!r} must be a positive number'
            raise DiagnosisError(msg)
        if self.shaft not in ('pinion', 'gear'):
            msg = f"family {self.name!r}: shaft={self.shaft!r} must be 'pinion' or 'gear'"
            raise DiagnosisError(msg)

    @property
    def is_tooth_family(self) -> bool:
        """Once per revolution of a gear wheel: a tooth fault, for which H is defined."""
        return self.order == 1.0

    def spec(self) -> str:
        """Return the ``NAME=ORDER@SHAFT`` text that :func:`parse_family` reads back."""
        return f'{self.name}={self.order:g}@{self.shaft}'


#: Tooth faults on either wheel: once per pinion or gear revolution.
DEFAULT_FAMILIES: tuple[FaultFamily, ...] = (
    FaultFamily('pinion', 1.0, 'pinion'),
    FaultFamily('gear', 1.0, 'gear'),
)


def parse_family(text: str) -> FaultFamily:
    """Parse ``NAME=ORDER`` or ``NAME=ORDER@SHAFT`` (shaft ``pinion`` by default).

    Examples
    --------
    >>> parse_family('BPFO=3.57')
    FaultFamily(name='BPFO', order=3.57, shaft='pinion')
    >>> parse_family('BPFI=5.43@gear').shaft
    'gear'

    """
    m = _FAMILY_RE.match(text)
    if not m:
        msg = f'family {text!r} is not of the form NAME=ORDER or NAME=ORDER@SHAFT (e.g. BPFO=3.57)'
        raise DiagnosisError(msg)
    name, order, shaft = m.group(1), m.group(2), m.group(3) or 'pinion'
    try:
        value = float(order)
    except ValueError:
        msg = f'family {text!r}: order={order!r} is not a number'
        raise DiagnosisError(msg) from None
    return FaultFamily(name, value, shaft)  # type: ignore[arg-type]


@dataclass(frozen=True)
class ShaftSpeeds:
    """Rotation and mesh frequencies of a gear pair.

    Attributes
    ----------
    pinion_hz, gear_hz, mesh_hz : float
        Pinion rate, gear rate ``f_p z_p / z_g`` and mesh frequency ``z_p f_p``, Hz.
    teeth_pinion, teeth_gear : int
        Tooth counts.
    source : str
        ``'rpm'`` (given speed, e.g. a tachometer) or ``'mesh'`` (estimated from the mesh
        frequency in the spectrum and the tooth counts).

    """

    pinion_hz: float
    gear_hz: float
    mesh_hz: float
    teeth_pinion: int
    teeth_gear: int
    source: str

    @property
    def mesh_period_s(self) -> float:
        """Tooth mesh period t_m = 1 / f_m, s."""
        return 1.0 / self.mesh_hz

    def shaft_hz(self, shaft: Shaft) -> float:
        """Rotation frequency of ``shaft``, Hz."""
        return self.pinion_hz if shaft == 'pinion' else self.gear_hz

    def teeth(self, shaft: Shaft) -> int:
        """Tooth count of ``shaft``'s wheel."""
        return self.teeth_pinion if shaft == 'pinion' else self.teeth_gear


def _check_teeth(teeth_pinion: int, teeth_gear: int) -> None:
    for name, z in (('teeth_pinion', teeth_pinion), ('teeth_gear', teeth_gear)):
        if int(z) != z or not 3 <= z <= 1000:
            msg = f'{name}={z!r} must be an integer tooth count in 3..1000'
            raise DiagnosisError(msg)


def speeds_from_rpm(rpm: float, teeth_pinion: int = 16, teeth_gear: int = 24) -> ShaftSpeeds:
    """Shaft and mesh frequencies from the pinion speed in rev/min.

    Examples
    --------
    >>> s = speeds_from_rpm(1500.0)
    >>> s.pinion_hz, s.mesh_hz, s.mesh_period_s
    (25.0, 400.0, 0.0025)

    """
    if not (rpm > 0 and math.isfinite(rpm)):
        msg = f'rpm={rpm!r} must be a positive pinion speed in rev/min'
        raise DiagnosisError(msg)
    _check_teeth(teeth_pinion, teeth_gear)
    fp = rpm / 60.0
    return ShaftSpeeds(pinion_hz=fp, gear_hz=fp * teeth_pinion / teeth_gear,
                       mesh_hz=fp * teeth_pinion, teeth_pinion=int(teeth_pinion),
                       teeth_gear=int(teeth_gear), source='rpm')


def _peak_freq(freqs: np.ndarray, amp: np.ndarray, i: int) -> float:
    """Parabolic interpolation of a spectral peak on the log amplitude."""
    if i <= 0 or i >= amp.shape[0] - 1:
        return float(freqs[i])
    a, b, c = np.log(np.maximum(amp[i - 1 : i + 2], 1e-300))
    den = a - 2 * b + c
    delta = 0.5 * (a - c) / den if den < 0 else 0.0
    return float(freqs[i] + np.clip(delta, -0.5, 0.5) * (freqs[1] - freqs[0]))


def estimate_speeds_from_mesh(
    signal: np.ndarray,
    fs_hz: float,
    teeth_pinion: int = 16,
    teeth_gear: int = 24,
    *,
    rpm_range: tuple[float, float] = (60.0, 12000.0),
    n_harmonics: int = 3,
) -> ShaftSpeeds:
    """Estimate the mesh frequency from the spectrum, then the shaft rates from tooth counts.

    The mesh frequency is taken as the candidate ``f`` in the range allowed by ``rpm_range``
    that maximises the harmonic sum ``sum_k log A(k f)``, k = 1..n_harmonics, of the
    Hann-windowed amplitude spectrum (mesh harmonics dominate a gearbox spectrum), plus half
    the log amplitudes at the shaft-rate sidebands ``f (1 +- 1/z_p)`` and ``f (1 +- 1/z_g)``
    (which a mere harmonic of a shaft rate lacks); it is
    doubled while its own line is below a quarter of the line at twice its frequency (a
    subharmonic that sidebands made win); the peak is then refined on the highest usable
    harmonic, where the relative resolution is finest.

    Parameters
    ----------
    signal : numpy.ndarray
        Raw vibration.
    fs_hz : float
        Sample rate, Hz.
    teeth_pinion, teeth_gear : int
        Tooth counts.
    rpm_range : (float, float)
        Plausible pinion speeds, rev/min.
    n_harmonics : int
        Mesh harmonics summed.

    Returns
    -------
    ShaftSpeeds
        With ``source='mesh'``.

    """
    _check_teeth(teeth_pinion, teeth_gear)
    x = np.asarray(signal, dtype=np.float64)
    n = x.shape[0]
    lo_rpm, hi_rpm = rpm_range
    if not 0 < lo_rpm < hi_rpm:
        msg = f'rpm_range={rpm_range!r} must be (low, high) with 0 < low < high'
        raise DiagnosisError(msg)
    f_lo = lo_rpm / 60.0 * teeth_pinion
    f_hi = min(hi_rpm / 60.0 * teeth_pinion, fs_hz / 2.0 / n_harmonics)
    df = fs_hz / n
    if f_hi <= f_lo or n * f_lo / fs_hz < 4:
        msg = (f'cannot estimate the mesh frequency: window of {n} samples at {fs_hz} Hz and '
               f'rpm_range={rpm_range} leave no resolvable mesh band')
        raise DiagnosisError(msg)
    amp = np.abs(np.fft.rfft((x - x.mean()) * hann(n)))
    freqs = np.arange(amp.shape[0]) * df
    # Local maximum over +-1 bin makes the score robust to a peak falling between bins.
    amp_max = np.maximum(np.maximum(amp, np.roll(amp, 1)), np.roll(amp, -1))
    log_amp = np.log(amp_max + amp.max() * 1e-12)
    cand = np.arange(f_lo, f_hi, df / 4.0)
    score = np.zeros(cand.shape[0])
    for k in range(1, n_harmonics + 1):
        score += np.interp(k * cand, freqs, log_amp)
    # Shaft-rate sidebands of the first mesh harmonic, at f +- f/z_p and f +- f/z_g: they
    # tell the mesh from a harmonic of a shaft rate (whose implied "shaft" has no lines).
    for z in (teeth_pinion, teeth_gear):
        for sign in (-1.0, 1.0):
            score += 0.5 * np.interp(cand * (1.0 + sign / z), freqs, log_amp)
    f0 = cand[int(np.argmax(score))]
    # Subharmonic guard: a mesh fundamental is rarely 4x weaker than its second harmonic, so
    # such a candidate is half the mesh frequency (sidebands made it win).
    for _ in range(2):
        if 2.0 * f0 > hi_rpm / 60.0 * teeth_pinion or 2.0 * f0 * n_harmonics >= fs_hz / 2.0:
            break
        a1, a2 = np.interp([f0, 2.0 * f0], freqs, amp_max)
        if a1 >= 0.25 * a2:
            break
        f0 *= 2.0
    # Refine on the highest harmonic below Nyquist.
    k_top = n_harmonics
    i_top = int(round(k_top * f0 / df))
    # The candidate grid step is df/4, so the harmonic is within +-k_top/4 bins; allow more.
    half = max(2, k_top)
    seg = slice(max(1, i_top - half), min(amp.shape[0] - 1, i_top + half + 1))
    i_peak = seg.start + int(np.argmax(amp[seg]))
    mesh = _peak_freq(freqs, amp, i_peak) / k_top
    fp = mesh / teeth_pinion
    return ShaftSpeeds(pinion_hz=fp, gear_hz=fp * teeth_pinion / teeth_gear, mesh_hz=mesh,
                       teeth_pinion=int(teeth_pinion), teeth_gear=int(teeth_gear),
                       source='mesh')


@dataclass(frozen=True)
class FamilyMatch:
    """How well one family's harmonics stand out of the envelope spectrum.

    Attributes
    ----------
    family : FaultFamily
        The family.
    nominal_hz : float
        ``order * f_shaft``, Hz.
    fundamental_hz : float
        Fundamental refined from the lines found (least squares through the origin of line
        frequency against harmonic number), Hz; ``nominal_hz`` when none was found.
    harmonics : tuple of int
        Harmonic numbers searched (those below the band limit and away from mesh multiples).
    found : tuple of int
        Harmonic numbers whose line stands ``min_snr`` above the local floor.
    snr : tuple of float
        Peak over local median floor, for each searched harmonic.
    line_hz : tuple of float
        Interpolated peak frequency of each searched harmonic, Hz.

    """

    family: FaultFamily
    nominal_hz: float
    fundamental_hz: float
    harmonics: tuple[int, ...]
    found: tuple[int, ...]
    snr: tuple[float, ...]
    line_hz: tuple[float, ...]

    @property
    def score(self) -> float:
        """Sum of the SNR of the lines found (0 when none)."""
        return float(sum(s for k, s in zip(self.harmonics, self.snr, strict=True)
                         if k in self.found))


@dataclass(frozen=True)
class FamilyAnalysis:
    """All families scored and the one that matched (if any).

    Attributes
    ----------
    matches : tuple of FamilyMatch
        One per family, in the configured order.
    best : FamilyMatch or None
        The matched family: most lines found, then highest score; ``None`` if no family has
        ``min_harmonics`` lines including the first or second harmonic.
    mesh_snr : float
        SNR of the mesh line in the envelope spectrum (0 when above the band limit).

    """

    matches: tuple[FamilyMatch, ...]
    best: FamilyMatch | None
    mesh_snr: float = field(default=0.0)


def _line(spec: EnvelopeSpectrum, f: float, tol_hz: float, floor_hz: float) -> tuple[float, float]:
    """Interpolated frequency and peak/floor ratio of the strongest bin within ``f +- tol``."""
    freqs, amp = spec.freqs_hz, spec.amplitude
    df = spec.resolution_hz
    i0 = max(1, int(math.floor((f - tol_hz) / df)))
    i1 = min(amp.shape[0] - 1, int(math.ceil((f + tol_hz) / df)) + 1)
    if i1 <= i0:
        return f, 0.0
    i = i0 + int(np.argmax(amp[i0:i1]))
    j0 = max(1, int((f - floor_hz) / df))
    j1 = min(amp.shape[0], int((f + floor_hz) / df) + 1)
    around = np.concatenate([amp[j0:i0], amp[i1:j1]])
    floor = float(median(around)) if around.size >= 4 else float(median(amp[1:]))
    floor = max(floor, spec.max_line * 1e-6, np.finfo(float).tiny)
    return _peak_freq(freqs, amp, i), float(amp[i] / floor)


def match_families(
    spectrum: EnvelopeSpectrum,
    families: Iterable[FaultFamily],
    speeds: ShaftSpeeds,
    *,
    max_freq_hz: float,
    n_harmonics: int = 5,
    rel_tol: float = 0.01,
    min_snr: float = 4.0,
    min_harmonics: int = 2,
) -> FamilyAnalysis:
    """Score every family's harmonic lines in an envelope spectrum.

    Parameters
    ----------
    spectrum : EnvelopeSpectrum
        Envelope spectrum of the band-passed signal.
    families : iterable of FaultFamily
        Candidates.
    speeds : ShaftSpeeds
        Shaft and mesh rates.
    max_freq_hz : float
        Highest line frequency searched: the envelope of a band ``B`` wide holds modulation
        frequencies up to ``B``, so lines above it cannot be told from their absence.
    n_harmonics : int
        Harmonics searched per family (the paper shows five pinion lines, Fig. 22b).
    rel_tol : float
        Search window half-width, relative to the line frequency (speed uncertainty); at
        least two spectral lines.
    min_snr : float
        Peak over local median floor for a line to count. For noise the envelope spectrum
        amplitude is Rayleigh-like, where ``P(A > 4 median) ~ 1e-5`` per line.
    min_harmonics : int
        Lines needed for a match; the first or the second harmonic must be among them.

    Returns
    -------
    FamilyAnalysis

    """
    fams: Sequence[FaultFamily] = tuple(families)
    if n_harmonics < 1 or min_harmonics < 1:
        msg = f'n_harmonics={n_harmonics} and min_harmonics={min_harmonics} must be >= 1'
        raise DiagnosisError(msg)
    df = spectrum.resolution_hz
    f_mesh = speeds.mesh_hz
    matches: list[FamilyMatch] = []
    for fam in fams:
        f0 = fam.order * speeds.shaft_hz(fam.shaft)
        harmonics: list[int] = []
        snrs: list[float] = []
        lines: list[float] = []
        for k in range(1, n_harmonics + 1):
            f = k * f0
            tol = max(2.0 * df, rel_tol * f)
            if f + tol > max_freq_hz:
                break
            # A line at a mesh multiple belongs to the mesh, not to this shaft.
            m = round(f / f_mesh)
            if m >= 1 and abs(f - m * f_mesh) < tol + 2.0 * df:
                continue
            floor_hz = max(10.0 * df, 0.5 * f0)
            fk, snr = _line(spectrum, f, tol, floor_hz)
            harmonics.append(k)
            snrs.append(snr)
            lines.append(fk)
        found = tuple(k for k, s in zip(harmonics, snrs, strict=True) if s >= min_snr)
        if found:
            ks = np.array(found, dtype=float)
            fs_found = np.array([lines[harmonics.index(k)] for k in found])
            fundamental = float(np.sum(ks * fs_found) / np.sum(ks * ks))
        else:
            fundamental = f0
        matches.append(FamilyMatch(family=fam, nominal_hz=f0, fundamental_hz=fundamental,
                                   harmonics=tuple(harmonics), found=found,
                                   snr=tuple(snrs), line_hz=tuple(lines)))
    eligible = [m for m in matches
                if len(m.found) >= min_harmonics and (1 in m.found or 2 in m.found)]
    best = max(eligible, key=lambda m: (len(m.found), m.score)) if eligible else None
    mesh_snr = 0.0
    if f_mesh + 2 * df < max_freq_hz:
        mesh_snr = _line(spectrum, f_mesh, max(2.0 * df, rel_tol * f_mesh),
                         max(10.0 * df, 0.25 * f_mesh))[1]
    return FamilyAnalysis(matches=tuple(matches), best=best, mesh_snr=mesh_snr)
