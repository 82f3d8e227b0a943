"""The diagnosis of Section 5: VMD -> IMF selection -> Fast Kurtogram -> envelope analysis.

One call, :func:`diagnose`, turns one window of the pinion acceleration into a
:class:`Diagnosis`: condition indicators (Eqs. 15-17), the Fast Kurtogram band, the envelope
spectrum, the harmonic family that matched (fault frequency = its fundamental, a shaft rate or
a configured multiple of one), the faulty shaft, and for a tooth fault whether one or two
teeth are spalled and the number H of healthy teeth between them.

Decision rule (all thresholds in :class:`~gear_diag_node.dsp.config.DiagnosisConfig`, defaults
in ``config/diag.yaml``):
a fault is detected when

1. the Fast Kurtogram band is impulsive: its spectral kurtosis is at least
   ``min_band_kurtosis`` (0.5; Gaussian noise gives 0, a steady mesh tone gives < 0, clipped
   to 0) *and* at least ``min_kurtosis_z`` (6) standard deviations of its Gaussian-noise
   estimate, so a long band of slightly non-Gaussian noise is not enough; and
2. a family's lines stand out of the envelope spectrum: at least ``min_harmonics`` (2) of its
   first ``n_harmonics`` (5) harmonics, the first or second among them, each ``min_line_snr``
   (4) times the local median floor. Mesh multiples are never counted for a shaft family.

3. for a tooth family (order 1), the synchronous average of the envelope over revolutions of
   that shaft, with its tooth-periodic part removed, shows one or two impulses at least
   ``h_min_peak_snr`` (8) robust standard deviations high (spalls give >= 13 in the tests;
   measured healthy gearboxes reach 6.7).

Before step 1 of the paper (VMD), the window's tooth-periodic part, its mean and mesh
harmonics k f_m, is subtracted (``mesh_residual``, see :mod:`.residual`): what every tooth
does the same way (stiffness steps at each engagement, transmission error) is not a fault,
and it is the most impulsive component of a spur-gear signal, so the kurtogram would
otherwise pick the band of the mesh impulses shared by all teeth. The kurtogram only offers
bands below ``fk_max_frequency_hz`` (the analysis span fs/2.56: above it lies the
acquisition's anti-alias transition band). RMS, kurtosis, S_a, crest factor and the
time-synchronous average are computed on the raw window.

Condition 1 keeps healthy gears quiet even when the mesh is amplitude-modulated at the shaft
rate (eccentricity gives shaft-rate lines in any envelope, but no impulses); condition 2 ties
the impulses to a shaft; condition 3 rejects a band whose kurtosis comes from the beating of
modulated mesh harmonics (smooth, not one impulse per revolution).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from gear_diag_node.dsp import stats as _stats
from gear_diag_node.dsp.baselines import emd_modes
from gear_diag_node.dsp.config import DiagnosisConfig
from gear_diag_node.dsp.envelope import (
    BandpassResult,
    EnvelopeSpectrum,
    band_edges,
    bandpass_analytic,
    envelope_spectrum,
)
from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.established import ChainParams, established_chain, refine_speeds
from gear_diag_node.dsp.families import (
    FamilyAnalysis,
    ShaftSpeeds,
    estimate_speeds_from_mesh,
    match_families,
    speeds_from_rpm,
)
from gear_diag_node.dsp.impulses import ImpulseAnalysis, estimate_h
from gear_diag_node.dsp.kurtogram import KurtogramBand, fast_kurtogram, max_level
from gear_diag_node.dsp.residual import mesh_residual
from gear_diag_node.dsp.result import Diagnosis, FaultKind
from gear_diag_node.dsp.selection import SelectionResult, select_imfs, select_vmd_imfs
from gear_diag_node.dsp.vmd import VMDResult, VMDWarmStart, vmd
from gear_msgs_py.validation import real_signal

__all__ = ['MAX_ABS_SAMPLE', 'MIN_SAMPLES', 'diagnose']

#: Fewest samples accepted: the Fast Kurtogram needs 2**8 for one level.
MIN_SAMPLES = 256
#: Largest |sample| accepted, far above any accelerometer (m/s^2): the Fast Kurtogram filters
#: in float32 (largest 3.4e38) and the statistics take fourth powers in float64, both finite
#: with a wide margin below it.
MAX_ABS_SAMPLE = 1e30


def _guard_s(bandwidth_hz: float) -> float:
    """End-effect guard: 8 time constants of the band-pass, at least 2 ms."""
    return max(8.0 / bandwidth_hz, 0.002)


def _as_signal(signal: Any, config: DiagnosisConfig) -> np.ndarray:
    x = real_signal(signal, min_length=MIN_SAMPLES, error=DiagnosisError)
    peak = float(np.max(np.abs(x)))
    if peak > MAX_ABS_SAMPLE:
        # Beyond this the float32 kurtogram nodes, the fourth moment (kurtosis, Eq. 16) or
        # the VMD's spectral power overflow: refuse the window instead of computing with inf.
        msg = (f'signal peak {peak:.3g} is out of range: samples must stay within '
               f'+-{MAX_ABS_SAMPLE:g} (m/s^2) for the kurtogram and statistics to stay finite')
        raise DiagnosisError(msg)
    if not np.ptp(x) > 0:
        msg = 'signal is constant: nothing to diagnose'
        raise DiagnosisError(msg)
    return x


def _decompose(
    x: np.ndarray, config: DiagnosisConfig, warm_start: VMDWarmStart | None
) -> tuple[np.ndarray | VMDResult | None, SelectionResult | None, VMDResult | None]:
    """(modes, selection, VMD result): the modes as an array (EMD) or the VMD result."""
    if config.method == 'fk':
        return None, None, None
    if config.method == 'vmd-fk':
        max_iter, tol, relative = int(config.vmd_max_iter), config.vmd_tol, False
        init_modes = 'zero'
        # Cold (offline, or the first streaming window): the configured solver; warm-started
        # windows track the previous state with a few ADMM sweeps.
        solver = config.vmd_solver if warm_start is None else 'admm'
        if warm_start is not None:
            # Tracking VMD: the ADMM continues from the previous window's state.
            if config.vmd_warm_max_iter > 0:
                max_iter = int(config.vmd_warm_max_iter)
            if config.vmd_warm_rel_tol > 0:
                tol, relative = config.vmd_warm_rel_tol, True
            if config.vmd_warm_modes == 'fixed_point':
                init_modes = 'fixed_point'
                if warm_start.modes is not None:
                    warm_start = VMDWarmStart(center_freqs=warm_start.center_freqs)
        res = vmd(x, alpha=config.vmd_alpha, tau=config.vmd_tau, K=int(config.vmd_K),
                  DC=False, init=int(config.vmd_init), tol=tol, max_iter=max_iter,
                  warm_start=warm_start, relative_tol=relative, init_modes=init_modes,
                  solver=solver)
        return res, select_vmd_imfs(res, threshold=config.corr_threshold), res
    modes = emd_modes(x, max_imf=int(config.emd_max_imf),
                      fixed_sifts=int(config.emd_fixed_sifts))
    return modes, select_imfs(x, modes, threshold=config.corr_threshold), None


@dataclass(frozen=True, eq=False)
class _BandAnalysis:
    band: KurtogramBand
    bp: BandpassResult
    spec: EnvelopeSpectrum
    fam: FamilyAnalysis
    imp: ImpulseAnalysis | None
    detected: bool
    kind: FaultKind
    notes: tuple[str, ...]


def _analyse_band(target: np.ndarray, band: KurtogramBand, speeds: ShaftSpeeds,
                  config: DiagnosisConfig) -> _BandAnalysis:
    """Run steps 3-5 on one Fast Kurtogram band: band-pass, envelope, families, impulses."""
    fs = float(config.fs_hz)
    notes: list[str] = []
    lo, hi = band_edges(band.center_hz, band.bandwidth_hz, fs)
    bp = bandpass_analytic(target, fs, lo, hi, transition=config.band_transition)
    spec = envelope_spectrum(bp.envelope, fs)
    fam = match_families(
        spec, config.families, speeds, max_freq_hz=min(band.bandwidth_hz, fs / 2.0),
        n_harmonics=int(config.n_harmonics), rel_tol=config.harmonic_rel_tol,
        min_snr=config.min_line_snr, min_harmonics=int(config.min_harmonics))
    impulsive = (band.kurtosis >= config.min_band_kurtosis
                 and band.z_score >= config.min_kurtosis_z)
    best = fam.best
    detected = bool(impulsive and best is not None)
    if not impulsive:
        notes.append(f'band {band.center_hz:.0f} Hz not impulsive: spectral kurtosis '
                     f'{band.kurtosis:.2f} (z = {band.z_score:.1f}); needs >= '
                     f'{config.min_band_kurtosis:g} and z >= {config.min_kurtosis_z:g}')
    if best is None:
        notes.append(f'band {band.center_hz:.0f} Hz: no fault family matched the envelope '
                     'spectrum')
    kind: FaultKind = 'healthy'
    imp: ImpulseAnalysis | None = None
    if detected and best is not None:
        if best.family.is_tooth_family:
            shaft = best.family.shaft
            imp = estimate_h(
                bp.envelope, fs, speeds.shaft_hz(shaft), speeds.teeth(shaft),
                min_peak_snr=config.h_min_peak_snr,
                min_second_ratio=config.h_min_second_ratio,
                min_second_over_third=config.h_min_second_over_third,
                guard_s=_guard_s(band.bandwidth_hz))
            if imp.kind == 'double':
                kind = 'double_tooth'
            elif imp.kind == 'single':
                kind = 'single_tooth'
            else:
                # Shaft-rate lines without an impulse per revolution: modulation (e.g.
                # eccentricity), not a spalled tooth.
                detected = False
                notes.append(f'{best.family.name} lines found but no impulse stands out of the '
                             'synchronous average of the envelope: not a tooth fault')
        else:
            kind = 'non_tooth'
    return _BandAnalysis(band=band, bp=bp, spec=spec, fam=fam, imp=imp, detected=detected,
                         kind=kind, notes=tuple(notes))


def diagnose(
    signal: Sequence[float] | np.ndarray,
    config: DiagnosisConfig,
    *,
    warm_start: VMDWarmStart | None = None,
    next_hop_samples: int | None = None,
) -> Diagnosis:
    """Diagnose one window of the pinion acceleration (Section 5 of the paper).

    Parameters
    ----------
    signal : array_like
        1-D window, m/s^2, sampled at ``config.fs_hz``.
    config : DiagnosisConfig
        Parameters.
    warm_start : VMDWarmStart, optional
        ``previous.vmd_warm_start`` of the previous window (``'vmd-fk'`` only; ignored by the
        other methods): VMD starts from its modes and centre frequencies instead of cold.
    next_hop_samples : int, optional
        Samples by which the next window will start later than this one. Given, the returned
        ``vmd_warm_start`` holds this window's modes shifted by that hop; ``None`` keeps only
        the centre frequencies (valid for any next window).

    Returns
    -------
    Diagnosis

    Raises
    ------
    DiagnosisError
        If the signal is not 1-D, finite, non-constant and at least 256 samples long, or the
        speed cannot be estimated.

    Examples
    --------
    >>> import numpy as np
    >>> fs = 8192.0
    >>> t = np.arange(8192) / fs
    >>> x = np.sin(2 * np.pi * 400.0 * t)
    >>> x += 0.01 * np.random.default_rng(0).standard_normal(t.size)
    >>> d = diagnose(x, DiagnosisConfig(fs_hz=fs, rpm=1500.0, method='fk'))
    >>> d.fault_detected, d.fault_kind, d.shaft_hz, d.mesh_hz
    (False, 'healthy', 25.0, 400.0)

    """
    t0 = time.perf_counter()
    x = _as_signal(signal, config)
    fs = float(config.fs_hz)
    notes: list[str] = []
    ind = _stats.signal_stats(x)

    if config.rpm is not None:
        speeds = speeds_from_rpm(config.rpm, config.teeth_pinion, config.teeth_gear)
    else:
        speeds = estimate_speeds_from_mesh(
            x, fs, config.teeth_pinion, config.teeth_gear,
            rpm_range=(config.rpm_min, config.rpm_max))
        notes.append(f'speed estimated from the mesh frequency {speeds.mesh_hz:.2f} Hz '
                     f'and z_p={config.teeth_pinion}: {speeds.pinion_hz * 60:.1f} rpm')

    if config.chain == 'established':
        return _diagnose_established(x, config, speeds, ind, notes, t0)

    analysed = x
    if config.mesh_residual:
        analysed = mesh_residual(x, fs, speeds.mesh_hz)
        if speeds.source != 'rpm':
            notes.append('mesh harmonics removed at the estimated mesh frequency: the highest '
                         'ones may cancel only partly')
    modes, selection, vmd_res = _decompose(analysed, config, warm_start)
    if selection is not None:
        if selection.fallback:
            notes.append(selection.note)
        target = selection.reconstructed
    else:
        target = analysed

    nlevel = config.fk_nlevel if config.fk_nlevel is not None else max_level(x.shape[0])
    min_bw = speeds.mesh_hz if config.fk_min_bandwidth_hz is None else config.fk_min_bandwidth_hz
    kg = fast_kurtogram(target, fs, nlevel=int(nlevel), min_bandwidth_hz=float(min_bw))
    f_max = fs / 2.56 if config.fk_max_frequency_hz is None else config.fk_max_frequency_hz
    bands = kg.candidates(int(config.fk_candidates), min_bandwidth_hz=float(min_bw),
                          max_frequency_hz=float(f_max))
    if not bands:
        bands = kg.candidates(1)
        notes.append(f'no kurtogram band of width >= {min_bw:.0f} Hz lies below '
                     f'{f_max:.0f} Hz: using the maximum')
    analyses = [_analyse_band(target, band, speeds, config) for band in bands]
    # The kurtogram maximum unless it shows no fault and a runner-up does.
    chosen = next((a for a in analyses if a.detected), analyses[0])
    notes += chosen.notes
    if chosen is not analyses[0]:
        notes.append(f'fault found in FK candidate band {analyses.index(chosen) + 1} of '
                     f'{len(analyses)}: the kurtogram maximum at '
                     f'{analyses[0].band.center_hz:.0f} Hz showed none')
    band, bp, spec, fam, imp = chosen.band, chosen.bp, chosen.spec, chosen.fam, chosen.imp
    detected, kind, best = chosen.detected, chosen.kind, chosen.fam.best
    h = imp.h_estimate if imp is not None and kind == 'double_tooth' else None
    h_raw = imp.h_raw if imp is not None and kind == 'double_tooth' else None
    h_conf = imp.h_confidence if imp is not None and kind == 'double_tooth' else 0.0
    interval = (imp.impulse_interval_s if imp is not None
                and kind in ('double_tooth', 'single_tooth') else None)

    tsa_source = _tsa_source(x, fs, speeds.pinion_hz, notes)

    warm_next: VMDWarmStart | None = None
    if vmd_res is not None:
        warm_next = (VMDWarmStart(center_freqs=vmd_res.center_freqs)
                     if next_hop_samples is None else vmd_res.warm_start(int(next_hop_samples)))

    return Diagnosis(
        fault_detected=detected,
        fault_kind=kind,
        fault_frequency_hz=best.fundamental_hz if detected and best is not None else None,
        fault_family=best.family.name if detected and best is not None else None,
        faulty_shaft=best.family.shaft if detected and best is not None else None,
        h_estimate=h,
        h_confidence=float(h_conf),
        h_raw=h_raw,
        impulse_interval_s=interval,
        band_center_hz=band.center_hz,
        band_width_hz=band.bandwidth_hz,
        band_kurtosis=band.kurtosis,
        band_kurtosis_z=band.z_score,
        fk_level=band.level,
        **_indicator_fields(ind, speeds),
        method=config.method,
        selected_imfs=selection.selected if selection is not None else (),
        imf_correlations=(tuple(float(r) for r in selection.correlations)
                          if selection is not None else ()),
        selection_fallback=bool(selection.fallback) if selection is not None else False,
        lines_found=best.found if detected and best is not None else (),
        notes=tuple(notes),
        n_samples=int(x.shape[0]),
        fs_hz=fs,
        processing_time_s=time.perf_counter() - t0,
        vmd_n_iter=vmd_res.n_iter if vmd_res is not None else None,
        vmd_converged=bool(vmd_res.converged) if vmd_res is not None else None,
        chain='paper',
        candidates=_paper_candidates(fam, detected),
        mode_source=modes,
        modes_center_hz=(np.asarray(vmd_res.center_freqs) * fs if vmd_res is not None
                         else None),
        reconstructed=target,
        kurtogram=kg,
        filtered=bp.filtered,
        envelope=bp.envelope,
        spectrum=spec,
        families=fam,
        impulses=imp,
        tsa_source=tsa_source,
        vmd_warm_start=warm_next,
    )


def _tsa_source(x: np.ndarray, fs: float, shaft_hz: float,
                notes: list[str]) -> tuple[np.ndarray, float, float] | None:
    """What :attr:`Diagnosis.tsa` averages, or None (and a note) without a whole revolution."""
    if math.floor((x.shape[0] - 1) / (fs / shaft_hz)) < 1:  # time_synchronous_average's test
        notes.append('window shorter than one pinion revolution: no time-synchronous average')
        return None
    return x, fs, shaft_hz


def _indicator_fields(ind: Any, speeds: ShaftSpeeds) -> dict[str, Any]:
    """The Diagnosis fields every chain fills alike: Eqs. 15-17, crest factor, speeds."""
    return {'kurtosis': ind.kurtosis, 'rms': ind.rms, 'sa': ind.sa,
            'crest_factor': ind.crest_factor, 'shaft_hz': speeds.pinion_hz,
            'gear_hz': speeds.gear_hz, 'mesh_hz': speeds.mesh_hz,
            'speed_source': speeds.source}


def _paper_candidates(fam: FamilyAnalysis, detected: bool) -> tuple[dict[str, Any], ...]:
    """The paper chain's family matches as ranked candidates (no sideband search)."""
    ranked = sorted(fam.matches, key=lambda m: (not (detected and m is fam.best),
                                                -len(m.found), -m.score))
    return tuple({'family': m.family.name, 'shaft': m.family.shaft, 'order': m.family.order,
                  'nominal_hz': m.nominal_hz, 'fundamental_hz': m.fundamental_hz,
                  'harmonics_found': list(m.found), 'sidebands_found': [],
                  'score': m.score, 'eligible': detected and m is fam.best}
                 for m in ranked)


def _diagnose_established(x: np.ndarray, config: DiagnosisConfig, speeds: ShaftSpeeds,
                          ind: _stats.SignalStats, notes: list[str], t0: float) -> Diagnosis:
    """The established chain (:mod:`.established`) on one window, as a :class:`Diagnosis`."""
    fs = float(config.fs_hz)
    params = ChainParams(
        bearing_band=config.bearing_band, n_harmonics=int(config.ses_harmonics),
        slip_tol=config.slip_tol, speed_tol=config.speed_tol, p_false=config.p_false,
        min_harmonics=min(int(config.min_harmonics), int(config.ses_harmonics)),
        fk_nlevel=config.fk_nlevel, fk_max_frequency_hz=config.fk_max_frequency_hz,
        band_transition=config.band_transition, min_band_kurtosis=config.min_band_kurtosis,
        min_kurtosis_z=config.min_kurtosis_z, h_min_peak_snr=config.h_min_peak_snr,
        h_min_second_ratio=config.h_min_second_ratio,
        h_min_second_over_third=config.h_min_second_over_third)
    if speeds.source == 'rpm':
        given = speeds.pinion_hz
        speeds, refined = refine_speeds(x, fs, speeds, config.speed_tol, p_false=config.p_false)
        if refined:
            notes.append(f'speed refined on the mesh harmonics: {given * 60:.2f} -> '
                         f'{speeds.pinion_hz * 60:.2f} rpm')
    res = established_chain(x, fs, speeds, config.families, params)
    notes += res.notes
    best = res.best
    branch = res.branch(best.family.name) if best is not None else res.branches[-1]
    imp = res.impulses
    kind: FaultKind = 'healthy'
    if best is not None:
        if best.family.is_tooth_family and imp is not None:
            kind = 'double_tooth' if imp.kind == 'double' else 'single_tooth'
        else:
            kind = 'non_tooth'
    else:
        notes.append('no family has enough significant harmonics (and, for a tooth family, '
                     'an impulse once per revolution in an impulsive band)')
    double = kind == 'double_tooth' and imp is not None
    tsa_source = _tsa_source(x, fs, speeds.pinion_hz, notes)
    band = branch.band
    return Diagnosis(
        fault_detected=best is not None,
        fault_kind=kind,
        fault_frequency_hz=best.fundamental_hz if best is not None else None,
        fault_family=best.family.name if best is not None else None,
        faulty_shaft=best.family.shaft if best is not None else None,
        h_estimate=imp.h_estimate if double else None,
        h_confidence=float(imp.h_confidence) if double else 0.0,
        h_raw=imp.h_raw if double else None,
        impulse_interval_s=(imp.impulse_interval_s if imp is not None
                            and kind in ('double_tooth', 'single_tooth') else None),
        band_center_hz=band.center_hz,
        band_width_hz=band.bandwidth_hz,
        band_kurtosis=band.kurtosis,
        band_kurtosis_z=band.z_score if band.null_sd > 0 else float('nan'),
        fk_level=band.level,
        **_indicator_fields(ind, speeds),
        method=f'established-{branch.name}',
        selected_imfs=(),
        imf_correlations=(),
        selection_fallback=False,
        lines_found=best.harmonics_found if best is not None else (),
        notes=tuple(notes),
        n_samples=int(x.shape[0]),
        fs_hz=fs,
        processing_time_s=time.perf_counter() - t0,
        chain='established',
        candidates=tuple(c.to_dict() for c in res.candidates),
        filtered=branch.bandpass.filtered,
        envelope=branch.bandpass.envelope,
        spectrum=branch.spectrum,
        impulses=imp,
        tsa_source=tsa_source,
    )
