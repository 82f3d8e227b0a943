"""The computation: simulate and diagnose every case the page reports."""

from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from paper.constants import (
    CASES,
    DIAG_YAML,
    FS_CONTROL_HZ,
    FS_HZ,
    N_SB_MAX,
    N_SB_PLOT,
    PAPER,
    RPM,
    SEED,
    SPEEDS_RPM,
)
from paper.measurements import (
    _non_mesh_mask,
    amplitude_spectrum,
    analysis_span_hz,
    band_limit,
    implied_snr_db,
    kurtosis_matched_snr_db,
    line_amplitude,
    max_mesh_line,
    max_non_mesh_line,
    mesh_period_peaks,
    period_from_autocorr,
    revolution_profile,
    sideband_lines,
    two_peak_spacing,
    visible_harmonics,
)


@dataclass(frozen=True)
class TvmsCase:
    """Mesh-stiffness reduction of one case over a revolution."""

    max_drop_rel: float  # largest k_m reduction relative to the healthy k_m
    times_s: tuple[float, ...] = ()  # time of each reduction into the revolution, s
    spacing_s: float | None = None  # two spalls: the shorter way round between them, s


@dataclass(frozen=True, eq=False)
class TvmsResult:
    """TVMS of the five cases over one pinion revolution (Figs. 7-9, 13-14)."""

    theta: np.ndarray  # pinion angle, rad
    t_s: np.ndarray  # the same as time at 1500 rpm, s
    k: dict[str, np.ndarray]  # k_m per case, N/m
    summary: Any  # TvmsSummary of the healthy pair
    t_m: float  # mesh period, s
    cases: dict[str, TvmsCase]


@dataclass(frozen=True, eq=False)
class SpallSignal:
    """The simulated a_py of one spalled case against the healthy one (Figs. 11-12, 15-16)."""

    sidebands: list[tuple[float, float]]  # (Hz, m/s^2) of n f_m +- f_s, n <= N_SB_MAX
    sideband_max: float
    sb_per_n: list[float]
    sideband_max_hz: float
    off_grid_max: float
    non_mesh_max_all: tuple[float, float]
    resid: np.ndarray  # a_py minus the healthy a_py, m/s^2
    profile: np.ndarray  # resid folded onto the pinion angle
    resid_peak_over_healthy_peak: float
    peaks: np.ndarray  # largest |a_py| per mesh period, m/s^2
    peak_hi: float
    peak_lo: float
    peak_ref: float
    period_s: float
    times_s: tuple[float, ...]
    spacing_s: float | None = None
    second_over_first: float | None = None


@dataclass(frozen=True, eq=False)
class SignalsResult:
    """Noise-free a_py of the five cases at 1500 rpm and the healthy spectrum's numbers."""

    res: dict[str, Any]  # SimulationResult per case
    shaft_hz: float
    mesh_hz: float
    t_m: float
    z: int
    spec: dict[str, np.ndarray]  # amplitude spectrum per case, m/s^2
    freqs: np.ndarray
    healthy_mesh_amp: float
    span_hz: float
    f_disp_hz: float
    healthy_non_mesh_max: float
    healthy_non_mesh_hz: float
    healthy_mesh_max: float
    healthy_non_mesh_span: tuple[float, float]
    healthy_mesh_max_span: float
    healthy_mesh_max_span_hz: float
    healthy_sideband_max: float
    healthy_peaks: np.ndarray
    stop_edge_hz: float
    stop_rms: dict[str, float]
    control_non_mesh_max: float
    control_mesh_max: float
    control_samples_per_mesh: float
    samples_per_mesh: float
    beat_samples: int
    beat_grid_hz: float
    healthy_line_on_beat_grid: bool
    cases: dict[str, SpallSignal]  # the spalled cases


@dataclass(frozen=True, eq=False)
class Table2Result:
    """RMS, kurtosis, S_a of the H = 0 pinion at three speeds, noise-free and noisy."""

    rows: dict[float, tuple[float, float, float]]
    signals: dict[float, np.ndarray]
    noisy: dict[float, tuple[float, float, float]]
    snr_kurt_db: float
    noise_std: float


@dataclass(frozen=True, eq=False)
class MethodAnalysis:
    """One method's diagnosis of one record and what the page measures on it."""

    d: Any  # gear_diag_node.dsp.result.Diagnosis
    found: tuple[int, ...]
    lines: tuple[float, ...]
    imp: Any  # ImpulseAnalysis
    env_period_s: float
    order: list[int] | None
    selected_1based: tuple[int, ...]
    guard_samples: int
    band_in_span: bool


@dataclass(frozen=True, eq=False)
class DiagRecord:
    """One diagnosed record (noise-free or noisy) and its three diagnoses."""

    snr_db: float
    signal: np.ndarray
    kurtosis: float
    measured_snr_db: float
    methods: dict[str, MethodAnalysis]


@dataclass(frozen=True, eq=False)
class DiagResult:
    """Section 5 on the H = 0 record, noise-free and over the SNR sweep."""

    records: dict[tuple[str, str], DiagRecord]
    snr_kurt_db: float
    snr_rms_db: float
    clean_rms: float
    main: DiagRecord
    clean: DiagRecord
    noise_std: float


@dataclass
class Context:
    """Everything computed, for the figures and the page (filled step by step)."""

    quick: bool
    progress: bool
    duration_s: float  # noise-free simulations (whole revolutions: 1 s = 25 at 1500 rpm)
    diag_duration_s: float  # the record diagnosed in Section 4 of the page
    out: Path
    tvms: TvmsResult | None = None
    signals: SignalsResult | None = None
    table2: Table2Result | None = None
    diag: DiagResult | None = None
    integrated: list[Any] = dataclasses.field(default_factory=list)  # Section5Result
    claims: list[Any] = dataclasses.field(default_factory=list)  # claims.Claim
    figures: dict[str, str] = dataclasses.field(default_factory=dict)


def _sim(rpm: float, teeth: tuple[int, ...], duration_s: float, noise_std: float = 0.0,
         seed: int | None = None) -> Any:
    from gear_sim_node.model import SimConfig, simulate

    cfg = SimConfig(rpm=rpm, spalled_teeth=teeth, duration_s=duration_s, fs_hz=FS_HZ,
                    noise_std_ms2=noise_std, seed=seed)
    return simulate(cfg)


def step_tvms(ctx: Context) -> None:
    """TVMS of the five cases over one pinion revolution; dip spacing and depth."""
    from gear_sim_node.model import SimConfig, build_mesh_stiffness

    cfg = SimConfig(rpm=RPM)
    n_pts = 16384
    healthy = build_mesh_stiffness(cfg.pair, (), cfg.spall)
    theta, k_h = healthy.revolution(n_pts)
    t_rev = 60.0 / RPM
    t_m = t_rev / cfg.pair.pinion.teeth
    out: dict[str, Any] = {'theta': theta, 't_s': theta / (2 * math.pi) * t_rev,
                           'k': {}, 'summary': healthy.summary()}
    for name, teeth in CASES.items():
        ms = healthy if not teeth else build_mesh_stiffness(cfg.pair, teeth, cfg.spall)
        _, k = ms.revolution(n_pts)
        out['k'][name] = k
        drop = k_h - k
        entry: dict[str, Any] = {'max_drop_rel': float(np.max(drop / k_h))}
        if len(teeth) == 2:
            tp = two_peak_spacing(np.clip(drop, 0, None), t_rev, 0.5 * t_m)
            entry['spacing_s'] = tp.spacing_s
            entry['times_s'] = (tp.first_s, tp.second_s)
        elif len(teeth) == 1:
            entry['times_s'] = (float(np.argmax(drop)) * t_rev / n_pts,)
        out[name] = entry
    out['t_m'] = t_m
    ctx.tvms = TvmsResult(theta=out['theta'], t_s=out['t_s'], k=out['k'],
                          summary=out['summary'], t_m=out['t_m'],
                          cases={name: TvmsCase(**out[name]) for name in CASES})


def step_signals(ctx: Context) -> None:
    """Noise-free a_py for the five cases at 1500 rpm: spacing, period, sidebands."""
    t_rev = 60.0 / RPM
    res = {name: _sim(RPM, teeth, ctx.duration_s) for name, teeth in CASES.items()}
    z = res['healthy'].config.pair.pinion.teeth
    shaft_hz = res['healthy'].config.shaft_hz
    mesh_hz = res['healthy'].config.mesh_hz
    t_m = 1.0 / mesh_hz
    out: dict[str, Any] = {'res': res, 'shaft_hz': shaft_hz, 'mesh_hz': mesh_hz, 't_m': t_m,
                           'z': z}
    healthy = res['healthy'].a_py
    f, a_h = amplitude_spectrum(healthy, FS_HZ)
    out['spec'] = {'healthy': a_h}
    out['freqs'] = f
    out['healthy_mesh_amp'] = line_amplitude(f, a_h, mesh_hz)
    span = analysis_span_hz(res['healthy'].config)
    out['span_hz'] = span
    f_disp = (N_SB_MAX + 0.5) * mesh_hz
    out['f_disp_hz'] = f_disp
    out['healthy_non_mesh_max'], out['healthy_non_mesh_hz'] = max_non_mesh_line(
        f, a_h, mesh_hz, f_disp)
    out['healthy_mesh_max'] = max_mesh_line(f, a_h, mesh_hz, f_disp)
    out['healthy_non_mesh_span'] = max_non_mesh_line(f, a_h, mesh_hz, span)
    out['healthy_mesh_max_span'] = max_mesh_line(f, a_h, mesh_hz, span)
    mesh_sel = ~_non_mesh_mask(f, mesh_hz) & (f > 0.5 * mesh_hz) & (f <= span)
    out['healthy_mesh_max_span_hz'] = float(f[mesh_sel][np.argmax(a_h[mesh_sel])])
    out['healthy_sideband_max'] = max(
        a for _, a in sideband_lines(f, a_h, mesh_hz, shaft_hz, n_mesh=N_SB_MAX))
    out['healthy_peaks'] = mesh_period_peaks(healthy, res['healthy'].pinion_angle_rad, z)
    # RMS above the anti-alias filter's stop-band edge (< -90 dB there): what is left is not
    # the band-limited physical response.
    from gear_sim_node.model.antialias import anti_alias_kernel

    kern = anti_alias_kernel(span, FS_HZ)
    stop = (kern.cutoff + kern.transition / 2.0) * FS_HZ
    out['stop_edge_hz'] = stop

    def band_rms(amp: np.ndarray) -> float:
        sel = f >= stop
        return float(np.sqrt(np.sum(amp[sel] ** 2) / 2.0))

    out['stop_rms'] = {'healthy': band_rms(a_h)}
    # Control: the same healthy run sampled with a whole number of samples per mesh period.
    from gear_sim_node.model import SimConfig, simulate

    ctrl = simulate(SimConfig(rpm=RPM, duration_s=ctx.duration_s, fs_hz=FS_CONTROL_HZ)).a_py
    fc, ac = amplitude_spectrum(ctrl, FS_CONTROL_HZ)
    out['control_non_mesh_max'], _ = max_non_mesh_line(fc, ac, mesh_hz, f_disp)
    out['control_mesh_max'] = max_mesh_line(fc, ac, mesh_hz, f_disp)
    out['control_samples_per_mesh'] = FS_CONTROL_HZ / mesh_hz
    # Samples per mesh period as a fraction p/q: the sampling pattern of the k_m jumps
    # repeats every p samples, so a sampling artefact lies on a grid of fs/p Hz.
    spm = Fraction(FS_HZ / mesh_hz).limit_denominator(100_000)
    out['samples_per_mesh'] = float(spm)
    out['beat_samples'] = spm.numerator
    out['beat_grid_hz'] = FS_HZ / spm.numerator
    g = out['beat_grid_hz']
    out['healthy_line_on_beat_grid'] = bool(
        abs(out['healthy_non_mesh_hz'] / g - round(out['healthy_non_mesh_hz'] / g)) < 1e-6)
    n_bins = 4096
    for name, r in res.items():
        if name == 'healthy':
            continue
        a = r.a_py
        resid = a - healthy
        _, amp = amplitude_spectrum(a, FS_HZ)
        out['spec'][name] = amp
        out['stop_rms'][name] = band_rms(amp)
        sb = sideband_lines(f, amp, mesh_hz, shaft_hz, n_mesh=N_SB_MAX)
        sb_all, _ = max_non_mesh_line(f, amp, mesh_hz, span)
        # Largest line in the displayed range that is not on the pinion-rate grid.
        df = float(f[1] - f[0])
        on_grid = np.abs(f / shaft_hz - np.round(f / shaft_hz)) * shaft_hz <= 1.5 * df
        sel = (~on_grid) & (f <= f_disp) & (f > 1.5 * df)
        off_grid = float(amp[sel].max()) if sel.any() else 0.0
        prof = revolution_profile(resid, r.pinion_angle_rad, n_bins)
        per_n = [max(line_amplitude(f, amp, n * mesh_hz - shaft_hz),
                     line_amplitude(f, amp, n * mesh_hz + shaft_hz))
                 for n in range(1, N_SB_PLOT + 1)]
        peaks = mesh_period_peaks(a, r.pinion_angle_rad, z)
        ref = float(np.median(peaks))
        entry: dict[str, Any] = {
            'sidebands': sb, 'sideband_max': max(a for _, a in sb), 'sb_per_n': per_n,
            'sideband_max_hz': max(sb, key=lambda t: t[1])[0], 'off_grid_max': off_grid,
            'non_mesh_max_all': sb_all, 'resid': resid, 'profile': prof,
            'resid_peak_over_healthy_peak': float(np.max(np.abs(resid))
                                                  / np.max(np.abs(healthy))),
            'peaks': peaks, 'peak_hi': float(peaks.max() / ref),
            'peak_lo': float(peaks.min() / ref), 'peak_ref': ref,
            'period_s': period_from_autocorr(resid, FS_HZ, 4 * t_m, smooth_s=t_m / 4),
        }
        if name != 'single':
            tp = two_peak_spacing(prof, t_rev, 0.5 * t_m)
            entry['spacing_s'] = tp.spacing_s
            entry['times_s'] = (tp.first_s, tp.second_s)
            entry['second_over_first'] = tp.second_over_first
        else:
            entry['times_s'] = (float(np.argmax(prof)) * t_rev / n_bins,)
        out[name] = entry
    cases = {name: SpallSignal(**out.pop(name)) for name in CASES if name != 'healthy'}
    ctx.signals = SignalsResult(**out, cases=cases)


def step_table2(ctx: Context) -> None:
    """Compute RMS, kurtosis and S_a of the H = 0 pinion at three speeds (Table 2).

    Noise-free, and plus one Gaussian sensor noise (white, fixed std) whose level gives the
    paper's EXPM kurtosis at
    1500 rpm (the only fitted number; the other speeds and S_a are then predictions).
    """
    from gear_sim_node.model import kurtosis, rms, sa_parameter

    rows = {}
    signals = {}
    for rpm in SPEEDS_RPM:
        a = _sim(rpm, CASES['H0'], ctx.duration_s).a_py
        rows[rpm] = (rms(a), kurtosis(a), sa_parameter(a))
        signals[rpm] = a
    snr = kurtosis_matched_snr_db(rows[RPM][1], PAPER['table2'][RPM][3])
    std = rows[RPM][0] / 10 ** (snr / 20.0)
    w = np.random.default_rng(SEED).standard_normal(signals[RPM].shape[0])
    noisy = {}
    for rpm in SPEEDS_RPM:
        x = signals[rpm] + std * w
        noisy[rpm] = (rms(x), kurtosis(x), sa_parameter(x))
    ctx.table2 = Table2Result(rows=rows, signals=signals, noisy=noisy, snr_kurt_db=snr,
                              noise_std=std)


def _diag_config(method: str) -> Any:
    from gear_diag_node.parameters import config_from_parameter_file

    # The paper's Section 5 chain (diag.yaml's default is the established chain).
    return config_from_parameter_file(DIAG_YAML, fs_hz=FS_HZ, rpm=RPM, method=method,
                                      chain='paper')


def _analyse(x: np.ndarray, method: str) -> MethodAnalysis:
    from gear_diag_node.dsp.impulses import estimate_h
    from gear_diag_node.dsp.pipeline import diagnose

    cfg = _diag_config(method)
    d = diagnose(x, cfg)
    found, lines = visible_harmonics(d.spectrum, d.shaft_hz, d.mesh_hz,
                                     min(PAPER['envelope_range_hz'], d.band_width_hz),
                                     cfg.min_line_snr, cfg.harmonic_rel_tol,
                                     cfg.teeth_pinion, cfg.teeth_gear)
    imp = d.impulses
    if imp is None:  # not a detected tooth fault: still look at the envelope (Fig. 22a claim)
        imp = estimate_h(d.envelope, FS_HZ, d.shaft_hz, cfg.teeth_pinion,
                         min_peak_snr=cfg.h_min_peak_snr,
                         min_second_ratio=cfg.h_min_second_ratio,
                         min_second_over_third=cfg.h_min_second_over_third,
                         guard_s=max(8.0 / d.band_width_hz, 0.002))
    # The band-pass rings at both ends: leave out the pipeline's guard (8 / bandwidth, >= 2 ms).
    guard = int(round(max(8.0 / d.band_width_hz, 0.002) * FS_HZ))
    env = d.envelope[guard:d.envelope.shape[0] - guard]
    period = period_from_autocorr(env - np.mean(env), FS_HZ, 4.0 / d.mesh_hz,
                                  smooth_s=0.25 / d.mesh_hz)
    order = None
    if d.modes_center_hz is not None:
        order = list(np.argsort(d.modes_center_hz, kind='stable'))
    elif d.modes is not None:
        order = list(range(d.modes.shape[0]))  # EMD: IMF1 is the highest frequency
    sel_1based: tuple[int, ...] = ()
    if order is not None:
        sel_1based = tuple(sorted(order.index(i) + 1 for i in d.selected_imfs))
    span = analysis_span_hz(_sim_config())
    return MethodAnalysis(d=d, found=found, lines=lines, imp=imp, env_period_s=period,
                          order=order, selected_1based=sel_1based, guard_samples=guard,
                          band_in_span=d.band_center_hz + d.band_width_hz / 2 <= span)


def _sim_config() -> Any:
    from gear_sim_node.model import SimConfig

    return SimConfig(rpm=RPM, fs_hz=FS_HZ)


MAIN = ('white', 'kurtosis-matched')


def step_diagnosis(ctx: Context) -> None:
    """Section 5 on the H = 0 record: noise-free, and plus noise over an SNR sweep.

    Noise: one Gaussian draw (seed ``SEED``), scaled to std = RMS(clean) / 10^(SNR/20);
    ``white`` is added after the anti-alias filter (the model's ``SensorNoise`` stage: a
    DAQ's own noise floor), ``band-limited`` is the same draw through that filter first
    (sensor/rig noise that enters before it). The main record is white noise at the SNR that
    gives the paper's EXPM kurtosis (Table 2, 1500 rpm).
    """
    from gear_sim_node.model import kurtosis, rms

    p = PAPER['table2'][RPM]
    t2 = ctx.table2
    assert t2 is not None
    n = int(round(ctx.diag_duration_s * FS_HZ))
    clean = t2.signals[RPM][:n]  # deterministic: the Table 2 run at 1500 rpm
    clean_rms = rms(clean)
    snr_kurt = t2.snr_kurt_db
    snr_rms = implied_snr_db(p[0], p[1])
    levels: dict[str, float] = {'30 dB': 30.0, '20 dB': 20.0, '10 dB': 10.0, '0 dB': 0.0,
                                'kurtosis-matched': snr_kurt, 'RMS-implied': snr_rms}
    if ctx.quick:
        levels = {k: levels[k] for k in ('kurtosis-matched',)}
    w = np.random.default_rng(SEED).standard_normal(n)
    noise = {'white': w, 'band-limited': band_limit(w, analysis_span_hz(_sim_config()), FS_HZ)}
    records: dict[tuple[str, str], DiagRecord] = {}
    jobs = [(('none', 'noise-free'), clean)]
    for kind, draw in noise.items():
        if ctx.quick and kind == 'band-limited':
            draw_levels = {'kurtosis-matched': snr_kurt}
        else:
            draw_levels = levels
        for label, snr in draw_levels.items():
            std = clean_rms / 10 ** (snr / 20.0)
            jobs.append(((kind, label), clean + std * draw))
    from tqdm import tqdm

    for key, x in tqdm(jobs, desc='diagnosis records', file=sys.stderr, unit='record',
                       leave=False, disable=not ctx.progress):
        snr = math.inf if key[0] == 'none' else levels.get(key[1], snr_kurt)
        records[key] = DiagRecord(
            snr_db=snr, signal=x, kurtosis=kurtosis(x),
            measured_snr_db=(math.inf if key[0] == 'none' else
                             20 * math.log10(clean_rms / rms(x - clean))),
            methods={method: _analyse(x, method) for method in ('vmd-fk', 'fk', 'emd-fk')})
    ctx.diag = DiagResult(records=records, snr_kurt_db=snr_kurt, snr_rms_db=snr_rms,
                          clean_rms=clean_rms, main=records[MAIN],
                          clean=records[('none', 'noise-free')],
                          noise_std=clean_rms / 10 ** (snr_kurt / 20.0))


def step_integrated(ctx: Context) -> None:
    """The Section 5 record at its kurtosis-matched noise, averaged over 30 s of revolutions.

    ``tools/accuracy_integrated.section5_integrated`` (the node's integrator, 1 s windows) on
    three noise seeds; quick: one seed, 5 s.
    """
    import accuracy_integrated

    t2 = ctx.table2
    assert t2 is not None
    seeds, seconds = ((0,), 5.0) if ctx.quick else ((0, 1, 2), 30.0)
    ctx.integrated = [accuracy_integrated.section5_integrated(
        snr_db=t2.snr_kurt_db, duration_s=seconds, seed=seed) for seed in seeds]
