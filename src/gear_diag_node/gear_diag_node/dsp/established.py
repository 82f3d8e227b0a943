r"""The established bearing and gear diagnostic chain, beside the paper's VMD-FK.

Two branches, because bearing and gear faults are different kinds of signal (Randall &
Antoni 2011 [1]_, Sec. 3.1; Antoni & Randall 2006 [2]_):

*Bearing branch* (every non-tooth family, e.g. BPFO/BPFI/BSF/FTF): a bearing fault is
second-order cyclostationary (its impulses jitter with the slip), a gear's signal is
deterministic. So the part synchronous with each shaft is removed (:func:`~.prewhiten.
synchronous_residual`, the order-domain/TSA residual, speed known), the residual is
cepstrally prewhitened (:func:`~.prewhiten.cepstral_prewhiten`, Sawalhi & Randall 2011),
the Fast Kurtogram (Antoni 2007) selects the most impulsive band of the prewhitened signal
among bands wide enough to hold the family's sidebands, and the squared envelope spectrum
(SES) of that band is scored (:func:`~.candidates.score_candidates`). This is the chain that
Smith & Randall 2015 [3]_ found to diagnose most of the CWRU records (their Method 2 with a
prewhitened, SK-selected band).

*Gear branch* (tooth families, order 1): a spalled tooth is periodic with its shaft, so the
synchronous part must *not* be removed, only what all teeth do alike: the mesh harmonics
(:func:`~.residual.mesh_residual`). The Fast Kurtogram on that residual selects the band
(at least twice the mesh frequency wide: the envelope's time resolution ``1/B`` is then half
a mesh period, so impulses one mesh period apart, H = 0, stay two resolution cells apart), the SES
of the band is scored, and a tooth candidate needs an impulse once per revolution in the
synchronous average of the envelope (:func:`~.impulses.estimate_h`), which also gives H.

Band width. A line at ``f`` in the envelope comes from sidebands ``f_c +- f`` of a carrier
``f_c``: both lie in the band only if it is at least ``2 f`` wide, so the narrowest band offered
is twice the highest line scored (harmonic plus sideband, slip included).

References
----------
.. [1] R. B. Randall, J. Antoni, "Rolling element bearing diagnostics - A tutorial",
   Mechanical Systems and Signal Processing 25(2), 485-520, 2011.
.. [2] J. Antoni, R. B. Randall, "The spectral kurtosis: application to the vibratory
   surveillance and diagnostics of rotating machines", Mechanical Systems and Signal
   Processing 20(2), 308-331, 2006.
.. [3] W. A. Smith, R. B. Randall, "Rolling element bearing diagnostics using the Case
   Western Reserve University data: A benchmark study", Mechanical Systems and Signal
   Processing 64-65, 100-131, 2015.

"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from gear_diag_node.dsp import fft
from gear_diag_node.dsp.candidates import (
    Candidate,
    CandidateRanking,
    line_threshold,
    score_candidates,
    slip_log_amplitude,
)
from gear_diag_node.dsp.envelope import (
    BandpassResult,
    EnvelopeSpectrum,
    band_edges,
    bandpass_analytic,
    envelope_spectrum,
    hann,
)
from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.families import FaultFamily, ShaftSpeeds
from gear_diag_node.dsp.impulses import ImpulseAnalysis, estimate_h
from gear_diag_node.dsp.kurtogram import (
    KurtogramBand,
    fast_kurtogram,
    level_for_bandwidth,
    max_level,
)
from gear_diag_node.dsp.prewhiten import cepstral_prewhiten, synchronous_residual
from gear_diag_node.dsp.residual import mesh_residual

__all__ = ['BAND_CHOICES', 'BranchResult', 'ChainParams', 'ChainResult', 'established_chain',
           'refine_speeds']

Progress = Callable[[str, float], None]
BandChoice = Literal['full', 'kurtogram']
BAND_CHOICES: tuple[str, ...] = ('full', 'kurtogram')


@dataclass(frozen=True)
class ChainParams:
    """Parameters of :func:`established_chain` (defaults: see ``config/diag.yaml``).

    Attributes
    ----------
    bearing_band : {'full', 'kurtogram'}
        Band whose SES the bearing branch scores: the whole analysis span below
        ``fk_max_frequency_hz`` of the prewhitened signal (Borghesani et al. 2013; Smith &
        Randall 2015, Sec. 3.2: prewhitening makes band selection largely unnecessary, and an
        argmax over bands is what flips under small perturbations), or the Fast Kurtogram's
        most impulsive band of it.
    n_harmonics : int
        Harmonics scored per family (Smith & Randall score the first three).
    slip_tol, speed_tol, p_false, min_harmonics
        See :func:`~gear_diag_node.dsp.candidates.score_candidates`.
    fk_nlevel : int or None
        Kurtogram depth (``None``: the deepest the window allows).
    fk_max_frequency_hz : float or None
        Highest band edge offered, Hz (``None``: ``fs / 2.56``).
    band_transition : float
        Raised-cosine edge of the band-pass, fraction of the band width.
    min_band_kurtosis, min_kurtosis_z : float
        Gear branch: the band must be impulsive (spectral kurtosis and its z-score against
        Gaussian noise, as in :mod:`.pipeline`): a healthy mesh gives smooth modulation at
        the shaft rates, whose envelope lines alone are no tooth fault (Antoni & Randall 2006).
    h_min_peak_snr, h_min_second_ratio, h_min_second_over_third : float
        Impulse detection for tooth candidates (see :func:`~.impulses.estimate_h`).

    """

    bearing_band: BandChoice = 'full'
    n_harmonics: int = 3
    slip_tol: float = 0.02
    speed_tol: float = 0.005
    p_false: float = 1e-3
    min_harmonics: int = 2
    fk_nlevel: int | None = None
    fk_max_frequency_hz: float | None = None
    band_transition: float = 0.1
    min_band_kurtosis: float = 0.5
    min_kurtosis_z: float = 6.0
    h_min_peak_snr: float = 8.0
    h_min_second_ratio: float = 0.3
    h_min_second_over_third: float = 1.2


@dataclass(frozen=True, eq=False)
class BranchResult:
    """One branch: the band it analysed, its SES and its candidates.

    Attributes
    ----------
    name : {'bearing', 'gear'}
        Which branch.
    band : KurtogramBand
        Band selected by the kurtogram.
    bandpass : BandpassResult
        The band-passed (prewhitened, for the bearing branch) signal and envelope.
    spectrum : EnvelopeSpectrum
        Squared envelope spectrum of the band.
    ranking : CandidateRanking
        Candidates of this branch's families.
    impulses : dict of str to ImpulseAnalysis
        Tooth candidates' impulse analysis, by family name.

    """

    name: str
    band: KurtogramBand
    bandpass: BandpassResult
    spectrum: EnvelopeSpectrum
    ranking: CandidateRanking
    impulses: dict[str, ImpulseAnalysis]


@dataclass(frozen=True, eq=False)
class ChainResult:
    """Outcome of :func:`established_chain`.

    Attributes
    ----------
    candidates : tuple of Candidate
        All families of both branches, ranked (eligible and confirmed first, then score).
    best : Candidate or None
        The diagnosis: the first candidate if it is eligible (and, for a tooth family, shows
        an impulse per revolution), else ``None`` (healthy).
    branch_of : dict of str to str
        ``'bearing'`` or ``'gear'`` for each family name.
    branches : tuple of BranchResult
        The branches run (one or two).
    impulses : ImpulseAnalysis or None
        Impulse analysis of the best candidate (tooth families only).
    notes : tuple of str
        Why candidates were demoted.

    """

    candidates: tuple[Candidate, ...]
    best: Candidate | None
    branch_of: dict[str, str]
    branches: tuple[BranchResult, ...]
    impulses: ImpulseAnalysis | None
    notes: tuple[str, ...]

    def branch(self, family: str) -> BranchResult:
        """The branch that scored ``family``."""
        name = self.branch_of[family]
        return next(b for b in self.branches if b.name == name)


def _max_line_hz(fams: Sequence[FaultFamily], speeds: ShaftSpeeds, p: ChainParams) -> float:
    top = 0.0
    for f in fams:
        f0 = f.order * speeds.shaft_hz(f.shaft)
        # The highest harmonic plus a shaft-rate sideband (the largest modulation searched).
        top = max(top, p.n_harmonics * f0 * (1.0 + p.slip_tol + p.speed_tol)
                  + speeds.shaft_hz(f.shaft))
    return top


def refine_speeds(x: np.ndarray, fs_hz: float, speeds: ShaftSpeeds, rel_tol: float, *,
                  p_false: float = 1e-3, n_harmonics: int = 8) -> tuple[ShaftSpeeds, bool]:
    """Refine a given speed on the mesh harmonics within ``+-rel_tol`` of it.

    A nominal speed or a tachometer may be off by a fraction of a percent; over a one-second
    window that is a tenth of a revolution of drift at 25 Hz, enough to smear a synchronous
    average and to leave the mesh harmonics in the mesh residual. Order tracking fixes the
    speed on the signal itself: the common relative offset ``s`` (``|s| <= 2 rel_tol``) that
    maximises the summed log amplitude of the first ``n_harmonics`` mesh harmonics below
    ``fs / 2.56`` (Hann window) is taken, then refined by parabolic interpolation on the highest
    of those harmonics whose peak is significant (see :func:`~.candidates.line_threshold`).
    Where no mesh harmonic is significant (a machine without that gear), the given speed is
    kept.

    Returns
    -------
    (ShaftSpeeds, bool)
        The speeds (``source`` unchanged) and whether they were refined.

    """
    y = np.asarray(x, dtype=np.float64)
    n = y.shape[0]
    f_m = speeds.mesh_hz
    ks = [k for k in range(1, n_harmonics + 1) if k * f_m * (1 + rel_tol) < fs_hz / 2.56]
    if not ks or rel_tol <= 0:
        return speeds, False
    amp = np.abs(fft.rfft((y - y.mean()) * hann(n)))
    df = fs_hz / n
    # Searched over twice the tolerance, so that an error at the tolerance is not at the edge;
    # the search reads no bin above the highest harmonic's end of it.
    step = 0.25 * df / (max(ks) * f_m)
    n_read = min(amp.shape[0], int(max(ks) * f_m * (1.0 + 2.0 * rel_tol + step) / df) + 3)
    log_amp = slip_log_amplitude(amp, n_read)
    freqs = np.arange(n_read) * df
    grid = np.arange(-2.0 * rel_tol, 2.0 * rel_tol + step / 2, step)
    total = np.zeros(grid.shape[0])
    for k in ks:
        total += np.interp(k * f_m * (1.0 + grid), freqs, log_amp)
    s0 = float(grid[int(np.argmax(total))])
    for k in sorted(ks, reverse=True):
        f = k * f_m * (1.0 + s0)
        i0, i1 = max(1, int(f / df) - 2), min(amp.shape[0] - 1, int(f / df) + 3)
        i = i0 + int(np.argmax(amp[i0:i1]))
        half = max(8, int(0.5 * speeds.pinion_hz / df))
        around = np.concatenate([amp[max(1, i - half):max(1, i - 3)], amp[i + 4:i + half]])
        if around.size < 8 or amp[i] < line_threshold(5, p_false) * np.median(around):
            continue
        a, b, c = np.log(np.maximum(amp[i - 1:i + 2], 1e-300))
        den = a - 2.0 * b + c
        delta = float(np.clip(0.5 * (a - c) / den, -0.5, 0.5)) if den < 0 else 0.0
        mesh = (i + delta) * df / k
        if abs(mesh / f_m - 1.0) > 2.0 * rel_tol:
            continue
        fp = mesh / speeds.teeth_pinion
        return ShaftSpeeds(pinion_hz=fp, gear_hz=fp * speeds.teeth_pinion / speeds.teeth_gear,
                           mesh_hz=mesh, teeth_pinion=speeds.teeth_pinion,
                           teeth_gear=speeds.teeth_gear, source=speeds.source), True
    return speeds, False


def _synchronous_rates(n: int, fs: float, speeds: ShaftSpeeds) -> list[float]:
    """Fundamental(s) of the gear pair's deterministic part.

    A gear pair repeats exactly after ``z_g / gcd(z_p, z_g)`` pinion revolutions (the
    hunting-tooth or assembly period: the same pairs of teeth meet again), so its
    deterministic part is the harmonics of ``f_a = f_p gcd(z_p, z_g) / z_g``, which include
    both shaft rates. If the window holds fewer than 8 such periods, the two shaft rates.
    The mesh frequency (a harmonic of both) is removed first.
    """
    f_a = speeds.pinion_hz * math.gcd(speeds.teeth_pinion, speeds.teeth_gear) / speeds.teeth_gear
    # The mesh harmonics first: they are the strongest lines by far, and removing them on
    # their own few-harmonic grid is accurate, so the long assembly-rate grid (thousands of
    # harmonics, where the grid interpolation is least accurate) only sees what is left.
    first = [speeds.mesh_hz] if n * speeds.mesh_hz / fs >= 8.0 else []
    if n * f_a / fs >= 8.0:
        return [*first, f_a]
    return [*first, speeds.pinion_hz, speeds.gear_hz]


def _select_band(y: np.ndarray, fs: float, min_bw: float, f_max: float, nlevel: int
                 ) -> KurtogramBand:
    # Only bands at least min(min_bw, fs/4) wide are searched (level 0, fs/2 wide, always
    # is one): the levels below the narrowest of them are not computed. A level beyond the
    # signal's is passed on for fast_kurtogram to refuse.
    searched = min(min_bw, fs / 4.0)
    if 1 <= nlevel <= max_level(y.shape[0]):
        nlevel = level_for_bandwidth(nlevel, fs, searched)
    kg = fast_kurtogram(y, fs, nlevel=nlevel, min_bandwidth_hz=min_bw)
    bands = kg.candidates(1, min_bandwidth_hz=min_bw, max_frequency_hz=f_max)
    if not bands:
        bands = kg.candidates(1, min_bandwidth_hz=searched)
    return bands[0]


def _ses(y: np.ndarray, fs: float, band: KurtogramBand, transition: float
         ) -> tuple[BandpassResult, EnvelopeSpectrum]:
    lo, hi = band_edges(band.center_hz, band.bandwidth_hz, fs)
    bp = bandpass_analytic(y, fs, lo, hi, transition=transition)
    return bp, envelope_spectrum(bp.envelope * bp.envelope, fs)


def established_chain(
    x: np.ndarray,
    fs_hz: float,
    speeds: ShaftSpeeds,
    families: Sequence[FaultFamily],
    params: ChainParams | None = None,
    *,
    progress: Progress | None = None,
) -> ChainResult:
    """Run the bearing and gear branches (see the module docstring) on one window.

    Parameters
    ----------
    x : numpy.ndarray
        Raw window, m/s^2 (any unit), sampled at ``fs_hz``.
    fs_hz : float
        Sample rate, Hz.
    speeds : ShaftSpeeds
        Shaft and mesh rates (known or estimated).
    families : sequence of FaultFamily
        Configured families: tooth families (order 1) go to the gear branch, the others to
        the bearing branch.
    params : ChainParams, optional
        Parameters.
    progress : callable, optional
        Called as ``progress(step, fraction)`` after each step.

    Returns
    -------
    ChainResult

    Raises
    ------
    DiagnosisError
        If the window is too short for the synchronous residual (8 revolutions of each shaft)
        or the mesh residual (8 mesh periods), or no family is given.

    """
    p = params if params is not None else ChainParams()
    if p.bearing_band not in BAND_CHOICES:
        msg = f'bearing_band={p.bearing_band!r} must be one of {BAND_CHOICES}'
        raise DiagnosisError(msg)
    fams = tuple(families)
    if not fams:
        msg = 'families must hold at least one FaultFamily'
        raise DiagnosisError(msg)
    y = np.asarray(x, dtype=np.float64)
    fs = float(fs_hz)
    nlevel = p.fk_nlevel if p.fk_nlevel is not None else max_level(y.shape[0])
    f_max = fs / 2.56 if p.fk_max_frequency_hz is None else float(p.fk_max_frequency_hz)
    bearing = [f for f in fams if not f.is_tooth_family]
    tooth = [f for f in fams if f.is_tooth_family]

    def report(step: str, frac: float) -> None:
        if progress is not None:
            progress(step, frac)

    branches: list[BranchResult] = []
    branch_of: dict[str, str] = {}
    score_kw = {'n_harmonics': p.n_harmonics, 'slip_tol': p.slip_tol,
                'speed_tol': p.speed_tol, 'p_false': p.p_false,
                'min_harmonics': p.min_harmonics}
    # The bearing branch's spectrum is also the test of a tooth candidate: what is periodic
    # with a shaft is removed before it, so shaft-rate lines that are still there come from
    # a modulated non-synchronous carrier (an inner race through the load zone), not from a
    # tooth (Randall & Antoni 2011, Sec. 3.1).
    r = synchronous_residual(y, fs, _synchronous_rates(y.shape[0], fs, speeds))
    w = cepstral_prewhiten(r)
    report('prewhitened', 0.25)
    top = _max_line_hz(fams, speeds, p)
    if p.bearing_band == 'full':
        band = KurtogramBand(level=0.0, row=0, band=0, center_hz=f_max / 2.0,
                             bandwidth_hz=f_max, kurtosis=float('nan'), null_sd=0.0)
    else:
        band = _select_band(w, fs, 2.0 * top, f_max, int(nlevel))
    bp, spec = _ses(w, fs, band, p.band_transition)
    survivors: set[str] = set()
    if tooth:
        check = score_candidates(spec, tooth, speeds, max_freq_hz=band.bandwidth_hz / 2.0,
                                 **score_kw)
        survivors = {c.family.name for c in check.candidates if c.eligible}
    if bearing:
        ranking = score_candidates(spec, bearing, speeds, max_freq_hz=band.bandwidth_hz / 2.0,
                                   **score_kw)
        branches.append(BranchResult('bearing', band, bp, spec, ranking, {}))
        branch_of.update({f.name: 'bearing' for f in bearing})
        report('bearing branch scored', 0.5)
    if tooth:
        r = mesh_residual(y, fs, speeds.mesh_hz)
        # Two impulses t_m apart (H = 0) need an envelope resolution 1/B of t_m / 2 or finer.
        band = _select_band(r, fs, 2.0 * speeds.mesh_hz, f_max, int(nlevel))
        bp, spec = _ses(r, fs, band, p.band_transition)
        ranking = score_candidates(spec, tooth, speeds, max_freq_hz=band.bandwidth_hz / 2.0,
                                   **score_kw)
        impulses: dict[str, ImpulseAnalysis] = {}
        guard = max(8.0 / band.bandwidth_hz, 0.002)
        for c in ranking.candidates:
            if c.eligible:
                sh = c.family.shaft
                impulses[c.family.name] = estimate_h(
                    bp.envelope, fs, speeds.shaft_hz(sh), speeds.teeth(sh),
                    min_peak_snr=p.h_min_peak_snr, min_second_ratio=p.h_min_second_ratio,
                    min_second_over_third=p.h_min_second_over_third, guard_s=guard)
        branches.append(BranchResult('gear', band, bp, spec, ranking, impulses))
        branch_of.update({f.name: 'gear' for f in tooth})
        report('gear branch scored', 0.9)

    notes: list[str] = []

    gear_impulsive = bool(tooth) and (
        branches[-1].band.kurtosis >= p.min_band_kurtosis
        and branches[-1].band.z_score >= p.min_kurtosis_z)
    if tooth and not gear_impulsive:
        b = branches[-1].band
        notes.append(f'gear branch band {b.center_hz:.0f} Hz not impulsive: spectral kurtosis '
                     f'{b.kurtosis:.2f} (z = {b.z_score:.1f}); needs >= '
                     f'{p.min_band_kurtosis:g} and z >= {p.min_kurtosis_z:g}')

    # An eligible bearing family with sidebands at a shaft rate is a carrier modulated by
    # that shaft; together with shaft-rate lines that survive the synchronous removal, it
    # explains that shaft's lines better than a tooth fault.
    modulated = {c.family.shaft for b in branches if b.name == 'bearing'
                 for c in b.ranking.candidates
                 if c.eligible and c.sidebands_found and c.modulation_hz is not None
                 and abs(c.modulation_hz - speeds.shaft_hz(c.family.shaft)) < 1e-9}
    survivors = {name for name in survivors
                 if next(f for f in tooth if f.name == name).shaft in modulated}

    def confirmed(c: Candidate) -> bool:
        if not c.eligible:
            return False
        if c.family.is_tooth_family:
            if not gear_impulsive:
                return False
            imp = branches[-1].impulses.get(c.family.name)
            if imp is None or imp.kind == 'none':
                return False
            if c.family.name in survivors:
                return False
        return True

    everything = [c for b in branches for c in b.ranking.candidates]
    for c in everything:
        if c.eligible and c.family.is_tooth_family and c.family.name in survivors:
            notes.append(f'{c.family.name}: its shaft-rate lines survive the removal of the '
                         'shaft-synchronous part and a bearing family shows sidebands at that '
                         'shaft rate: modulation of a non-synchronous source (e.g. an inner '
                         'race through the load zone), not a tooth fault')
        elif c.eligible and not confirmed(c):
            notes.append(f'{c.family.name}: shaft-rate lines but no impulse once per '
                         'revolution in the synchronous average: modulation, not a tooth fault')
        elif c.note and c.harmonics_found:
            notes.append(f'{c.family.name}: {c.note}')
    everything.sort(key=lambda c: (not confirmed(c), not c.eligible, -c.score))
    best = everything[0] if everything and confirmed(everything[0]) else None
    imp = None
    if best is not None and best.family.is_tooth_family:
        imp = branches[-1].impulses[best.family.name]
    report('done', 1.0)
    return ChainResult(candidates=tuple(everything), best=best, branch_of=branch_of,
                       branches=tuple(branches), impulses=imp, notes=tuple(notes))
