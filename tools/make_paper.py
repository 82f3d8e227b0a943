"""Reproduce the figures and tables of Shi et al. with this suite, side by side with the paper's.

Writes ``docs/paper/README.md`` (one Markdown page) and ``docs/paper/*.png``:

* TVMS of the healthy, single-spall and double-spall (H = 0, 1, 2) pinions (Figs. 7-9, 13-14);
* simulated a_py and its spectrum for the same cases (Figs. 10-12, 15-16), with the
  (H + 1) t_m impulse spacing and the pinion-rate sidebands marked;
* Table 2 (RMS, kurtosis, S_a at 1500/3000/4500 rpm) beside the paper's SIM and EXPM columns;
* the diagnosis of Section 5 (VMD K = 7, alpha = 2000; IMF correlations; Fast Kurtogram;
  envelope spectra of VMD-FK, FK and EMD-FK; Figs. 19-24) on the noise-free simulated signal
  and on it plus Gaussian noise at the SNR that makes its kurtosis the paper's measured one
  (Table 2, EXPM, 1500 rpm), with an SNR sweep for white and band-limited noise;
* a table of every quantitative claim of the paper with our value and a verdict computed
  from our numbers (reproduced / partly / not reproduced).

Every number on the page is computed here at run time from the public APIs of
``gear_sim_node.model`` and ``gear_diag_node.dsp.pipeline``; the only literals are the paper's
own values (``PAPER``), quoted as such, and the tolerances of the verdicts (``TOL``), stated on
the page. Nothing here tunes the model or the pipeline.

Usage: python tools/make_paper.py [--out DIR] [--quick] [--no-progress]

``--quick`` simulates and diagnoses 0.2 s records (5 revolutions) with two noisy records
(for the test); the default uses the paper's 1 s records (about 40 s of CPU in all).
Records are whole revolutions at every speed, so every pinion-order line falls on a
spectral bin.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DIAG_YAML = REPO / 'src' / 'gear_diag_node' / 'config' / 'diag.yaml'
DEFAULT_OUT = REPO / 'docs' / 'paper'
FS_HZ = 65536.0  # Section 4: B&K 3560C at 65,536 Hz, 1 s records
RPM = 1500.0
SEED = 20260613
# Spalled pinion teeth for each case; tooth 0 enters contact at t = 0.
CASES: dict[str, tuple[int, ...]] = {
    'healthy': (), 'single': (0,), 'H0': (0, 1), 'H1': (0, 2), 'H2': (0, 3)}
CASE_TITLE = {'healthy': 'healthy pinion (Figs. 7, 10)',
              'single': 'single spalled tooth (Figs. 8, 11)',
              'H0': 'adjacent spalled teeth, H = 0 (Figs. 9, 12)',
              'H1': 'two spalled teeth, H = 1 (Figs. 13, 15)',
              'H2': 'two spalled teeth, H = 2 (Figs. 14, 16)'}
SPEEDS_RPM = (1500.0, 3000.0, 4500.0)
N_SB_MAX = 5  # sidebands n f_m +- f_s, n = 1..N_SB_MAX, for the headline maximum (our choice)
N_SB_PLOT = 12  # ... and the range shown per harmonic
METHOD_FIG = {'vmd-fk': 'Fig. 22(b)', 'fk': 'Fig. 23', 'emd-fk': 'Fig. 24'}

#: The paper's own numbers (quoted; never computed).
PAPER: dict[str, Any] = {
    'impulse_spacing_s': {'H0': 0.0025, 'H1': 0.005, 'H2': 0.0075},
    'impulse_period_s': 0.04,
    'shaft_hz': 25.0,
    'mesh_hz': 400.0,
    'sideband_max': {'H0': 0.019, 'H1': 0.015, 'H2': 0.011},
    'table2': {  # rpm: (RMS SIM, RMS EXPM, kurtosis SIM, kurtosis EXPM, S_a SIM, S_a EXPM)
        1500.0: (1.225, 5.573, 10.376, 3.189, 17.098, 3.328),
        3000.0: (1.857, 9.132, 6.452, 2.927, 5.336, 3.065),
        4500.0: (15.912, 17.877, 2.410, 3.107, 2.565, 3.230)},
    'fk_center_hz': 20992.0,
    'fk_bandwidth_hz': 1024.0,
    'vmd_fk_lines_hz': (26.05, 50.09, 76.14, 102.19, 126.24),
    'harmonics_visible': {'vmd-fk': 5, 'fk': 1, 'emd-fk': 2},
    'imfs_above': (2,),
    'corr_threshold': 0.6,
    'vmd_K': 7,
    'vmd_alpha': 2000.0,
    'envelope_range_hz': 500.0,
}

#: Tolerances of the verdicts (ours against the paper's), stated on the page.
TOL = {
    'spacing_frac_tm': 0.1,      # impulse/dip spacing within 0.1 t_m of (H + 1) t_m
    'period_rel': 0.01,          # impulse period within 1 %
    'value_rel_reproduced': 0.25,  # a dimensionless value within 25 %: reproduced
    'value_rel_partly': 1.0,       # within a factor 2: partly
    'sideband_over_healthy': 100.0,  # a spall's sideband stands 100x above the healthy level
    'healthy_non_mesh_rel': 1e-3,  # healthy: non-mesh lines 60 dB below the largest mesh line
    'spike_ratio': 1.5,            # raw a_py: a spalled tooth's mesh-period peak 1.5x the others
    'visible_change': 0.1,         # ... or at least changed by 10 % (partly)
}
#: Control sample rate with a whole number of samples per mesh period at 1500 rpm (160).
FS_CONTROL_HZ = 64000.0

Verdict = str
REPRODUCED, PARTLY, NOT_REPRODUCED = 'reproduced', 'partly', 'not reproduced'


# --------------------------------------------------------------------------------------------
# Measurements and claim checks (pure functions, tested in tests/test_make_paper.py)
# --------------------------------------------------------------------------------------------

def implied_snr_db(sim_rms: float, expm_rms: float) -> float:
    """SNR of a record whose RMS is ``expm_rms`` if it is ``sim_rms`` of signal plus noise.

    ``EXPM^2 = SIM^2 + noise^2`` (uncorrelated noise), so ``SNR = 20 log10(SIM / noise)``.

    Raises
    ------
    ValueError
        If ``expm_rms <= sim_rms`` (no room for noise) or either is not positive.
    """
    if not (sim_rms > 0 and expm_rms > 0):
        msg = f'sim_rms={sim_rms!r} and expm_rms={expm_rms!r} must be positive'
        raise ValueError(msg)
    if expm_rms <= sim_rms:
        msg = f'expm_rms={expm_rms!r} must exceed sim_rms={sim_rms!r} to imply any noise'
        raise ValueError(msg)
    noise = math.sqrt(expm_rms**2 - sim_rms**2)
    return 20.0 * math.log10(sim_rms / noise)


def kurtosis_matched_snr_db(kurt_signal: float, kurt_target: float) -> float:
    """SNR at which independent Gaussian noise turns a signal's kurtosis into ``kurt_target``.

    For zero-mean x and Gaussian n with u = var(n) / var(x), Eq. 16 gives
    K(x + n) = (K_x + 6u + 3u^2) / (1 + u)^2, so u = sqrt((K_x - 3) / (K_t - 3)) - 1 and
    SNR = -10 log10(u) dB.

    Raises
    ------
    ValueError
        If ``kurt_target`` is not in (3, kurt_signal): Gaussian noise cannot reach it.
    """
    if not 3.0 < kurt_target < kurt_signal:
        msg = (f'kurt_target={kurt_target!r} must lie in (3, kurt_signal={kurt_signal!r}) for '
               'Gaussian noise to reach it')
        raise ValueError(msg)
    u = math.sqrt((kurt_signal - 3.0) / (kurt_target - 3.0)) - 1.0
    return -10.0 * math.log10(u)


def two_impulse_gain(h: int, teeth: int, k: int = 1) -> float:
    """Gain of two equal once-per-revolution events (H + 1) t_m apart over one event.

    At the line n f_m +- k f_s: |1 + exp(i 2 pi k (H + 1) / z)| = 2 |cos(pi k (H + 1) / z)|.

    The mesh part of the phase, 2 pi n (H + 1), is a whole number of turns, so the gain is
    the same at every mesh harmonic n.
    """
    return 2.0 * abs(math.cos(math.pi * k * (h + 1) / teeth))


def mesh_period_peaks(x: np.ndarray, angle_rad: np.ndarray, teeth: int) -> np.ndarray:
    """Largest ``|x|`` in each of the ``teeth`` mesh periods of a revolution.

    Mesh periods are pinion angle mod 2 pi in steps of 2 pi / z, over the whole record.
    """
    pitch = 2.0 * math.pi / teeth
    idx = np.minimum((np.mod(angle_rad, 2.0 * math.pi) / pitch).astype(np.int64), teeth - 1)
    out = np.zeros(teeth)
    np.maximum.at(out, idx, np.abs(np.asarray(x, dtype=float)))
    return out


def band_limit(noise: np.ndarray, cutoff_hz: float, fs_hz: float) -> np.ndarray:
    """Pass white noise through the acquisition's anti-alias filter.

    The filter is the model's Kaiser-sinc kernel
    (:func:`gear_sim_node.model.antialias.anti_alias_kernel`); the output is rescaled to the
    input's standard deviation: sensor noise that enters before the filter, as in a real DAQ.
    """
    from gear_sim_node.model.antialias import anti_alias_kernel

    taps = anti_alias_kernel(cutoff_hz, fs_hz).taps
    y = np.convolve(np.asarray(noise, dtype=float), taps, mode='same')
    return y * (np.std(noise) / np.std(y))


def amplitude_spectrum(x: np.ndarray, fs_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Single-sided amplitude spectrum, rectangular window: ``2 |X_k| / N`` (DC: ``|X_0| / N``).

    A sinusoid of amplitude A on a bin (an integer number of periods in the record) gives a
    line of height A, in the unit of ``x``.
    """
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    amp = np.abs(np.fft.rfft(x)) * (2.0 / n)
    amp[0] /= 2.0
    if n % 2 == 0:
        amp[-1] /= 2.0
    return np.fft.rfftfreq(n, 1.0 / fs_hz), amp


def line_amplitude(freqs_hz: np.ndarray, amp: np.ndarray, f_hz: float) -> float:
    """Largest amplitude within one bin of ``f_hz`` (robust to a record not on the bin grid)."""
    df = float(freqs_hz[1] - freqs_hz[0])
    i = int(round(f_hz / df))
    lo, hi = max(i - 1, 0), min(i + 2, amp.shape[0])
    return float(amp[lo:hi].max()) if hi > lo else 0.0


def sideband_lines(freqs_hz: np.ndarray, amp: np.ndarray, mesh_hz: float, shaft_hz: float,
                   *, n_mesh: int = 5, orders: Sequence[int] = (1,)
                   ) -> list[tuple[float, float]]:
    """(frequency, amplitude) of the sidebands ``n f_m +- k f_s``, n = 1..n_mesh, k in orders."""
    out = []
    for n in range(1, n_mesh + 1):
        for k in orders:
            for sign in (-1, 1):
                f = n * mesh_hz + sign * k * shaft_hz
                if 0 < f < freqs_hz[-1]:
                    out.append((f, line_amplitude(freqs_hz, amp, f)))
    return out


def _non_mesh_mask(freqs_hz: np.ndarray, mesh_hz: float) -> np.ndarray:
    df = float(freqs_hz[1] - freqs_hz[0])
    m = np.round(freqs_hz / mesh_hz)
    return ~((m >= 1) & (np.abs(freqs_hz - m * mesh_hz) <= 1.5 * df)) & (freqs_hz > 1.5 * df)


def max_non_mesh_line(freqs_hz: np.ndarray, amp: np.ndarray, mesh_hz: float,
                      f_max_hz: float) -> tuple[float, float]:
    """Return the largest line in (0, f_max] not within one bin of a mesh harmonic.

    Returns (amplitude, frequency), or (0, nan) if there is none.
    """
    sel = _non_mesh_mask(freqs_hz, mesh_hz) & (freqs_hz <= f_max_hz)
    if not sel.any():
        return 0.0, math.nan
    i = int(np.argmax(np.where(sel, amp, -np.inf)))
    return float(amp[i]), float(freqs_hz[i])


def max_mesh_line(freqs_hz: np.ndarray, amp: np.ndarray, mesh_hz: float,
                  f_max_hz: float) -> float:
    """Largest mesh-harmonic line in (0, f_max]."""
    sel = ~_non_mesh_mask(freqs_hz, mesh_hz) & (freqs_hz > 0.5 * mesh_hz) & (
        freqs_hz <= f_max_hz)
    return float(amp[sel].max()) if sel.any() else 0.0


def revolution_profile(x: np.ndarray, angle_rad: np.ndarray, n_bins: int) -> np.ndarray:
    """Mean of ``x**2`` in ``n_bins`` equal bins of pinion angle mod 2 pi (one revolution)."""
    phase = np.mod(np.asarray(angle_rad, dtype=float), 2.0 * math.pi) / (2.0 * math.pi)
    idx = np.minimum((phase * n_bins).astype(np.int64), n_bins - 1)
    energy = np.bincount(idx, weights=np.asarray(x, dtype=float) ** 2, minlength=n_bins)
    count = np.bincount(idx, minlength=n_bins)
    return np.where(count > 0, energy / np.maximum(count, 1), 0.0)


@dataclass(frozen=True)
class TwoPeaks:
    """Two largest peaks of a periodic profile (one revolution)."""

    first_s: float
    second_s: float
    spacing_s: float  # the shorter way round
    second_over_first: float


def two_peak_spacing(profile: np.ndarray, period_s: float, min_separation_s: float
                     ) -> TwoPeaks:
    """Largest peak, then the largest one at least ``min_separation_s`` away (circularly)."""
    p = np.asarray(profile, dtype=float)
    n = p.shape[0]
    dt = period_s / n
    i1 = int(np.argmax(p))
    d = np.abs(np.arange(n) - i1)
    d = np.minimum(d, n - d) * dt
    masked = np.where(d >= min_separation_s, p, -np.inf)
    i2 = int(np.argmax(masked))
    gap = abs(i2 - i1) * dt
    spacing = min(gap, period_s - gap)
    ratio = float(p[i2] / p[i1]) if p[i1] > 0 else 0.0
    return TwoPeaks(first_s=i1 * dt, second_s=i2 * dt, spacing_s=spacing,
                    second_over_first=ratio)


def period_from_autocorr(x: np.ndarray, fs_hz: float, min_lag_s: float,
                         smooth_s: float = 0.0) -> float:
    """Lag (s) of the autocorrelation maximum of the energy ``x**2`` beyond ``min_lag_s``.

    The energy is first smoothed by a moving average of ``smooth_s`` (0: none), so that a
    period that is not a whole number of samples does not lose to a multiple of it that
    happens to fall closer to the sample grid. Biased estimate (divided by N), so of equally
    aligned multiples the shortest wins.
    """
    e = np.asarray(x, dtype=float) ** 2
    w = int(round(smooth_s * fs_hz))
    if w > 1:
        e = np.convolve(e, np.ones(w) / w, mode='same')
    e = e - e.mean()
    n = e.shape[0]
    spec = np.fft.rfft(e, 2 * n)
    ac = np.fft.irfft(spec * np.conj(spec))[:n]
    lo = max(1, int(math.ceil(min_lag_s * fs_hz)))
    hi = n // 2
    if hi <= lo:
        msg = f'record of {n / fs_hz:.3f} s is too short for lags beyond {min_lag_s} s'
        raise ValueError(msg)
    return (lo + int(np.argmax(ac[lo:hi]))) / fs_hz


def analysis_span_hz(config: Any) -> float:
    """Upper end of the analysed band: the model's anti-alias cutoff, else fs / 2.56.

    fs / 2.56 is the usual analyser span (25.6 kHz at 65,536 Hz, the paper's B&K 3560C);
    above it a real acquisition shows only the filter's transition band.
    """
    cutoff = float(getattr(config, 'anti_alias_cutoff_hz', 0.0) or 0.0)
    return cutoff if cutoff > 0 else float(config.fs_hz) / 2.56


def trend(values: Sequence[float]) -> str:
    """``'rises'``, ``'falls'`` (strictly monotonic) or ``'mixed'``."""
    d = np.diff(np.asarray(values, dtype=float))
    if np.all(d > 0):
        return 'rises'
    if np.all(d < 0):
        return 'falls'
    return 'mixed'


def verdict_value(ours: float, paper: float, *,
                  rel_reproduced: float = TOL['value_rel_reproduced'],
                  rel_partly: float = TOL['value_rel_partly']) -> Verdict:
    """Compare a value with the paper's.

    Reproduced within ``rel_reproduced`` of the paper's value, partly within a factor
    ``1 + rel_partly``, else not reproduced.
    """
    if not (math.isfinite(ours) and paper != 0):
        return NOT_REPRODUCED
    if abs(ours - paper) <= rel_reproduced * abs(paper):
        return REPRODUCED
    ratio = ours / paper
    if ratio > 0 and 1.0 / (1.0 + rel_partly) <= ratio <= 1.0 + rel_partly:
        return PARTLY
    return NOT_REPRODUCED


def verdict_spacing(ours_s: float, paper_s: float, mesh_period_s: float,
                    frac: float = TOL['spacing_frac_tm']) -> Verdict:
    """Reproduced when within ``frac`` mesh periods of the paper's spacing."""
    if not math.isfinite(ours_s):
        return NOT_REPRODUCED
    return REPRODUCED if abs(ours_s - paper_s) <= frac * mesh_period_s else NOT_REPRODUCED


def verdict_order(ours: Sequence[float], paper: Sequence[float]) -> Verdict:
    """Reproduced when ours are ranked as the paper's (strictly), else not reproduced."""
    rank_o = list(np.argsort(-np.asarray(ours, dtype=float), kind='stable'))
    rank_p = list(np.argsort(-np.asarray(paper, dtype=float), kind='stable'))
    distinct = len(set(np.round(np.asarray(ours, dtype=float), 15))) == len(ours)
    return REPRODUCED if rank_o == rank_p and distinct else NOT_REPRODUCED


def verdict_trend(ours: Sequence[float], expected: str) -> Verdict:
    """Reproduced when ``trend(ours) == expected``."""
    return REPRODUCED if trend(ours) == expected else NOT_REPRODUCED


def verdict_band(center_hz: float, width_hz: float, paper_center_hz: float,
                 paper_width_hz: float) -> Verdict:
    """Compare a Fast Kurtogram band with the paper's.

    Reproduced: the bands overlap and the widths agree within a factor 2; partly: they
    overlap with widths within a factor 8; not reproduced otherwise (disjoint, or a band so
    wide or narrow that overlapping says nothing).
    """
    overlap = abs(center_hz - paper_center_hz) < (width_hz + paper_width_hz) / 2
    ratio = width_hz / paper_width_hz
    if not overlap or not 1.0 / 8.0 <= ratio <= 8.0:
        return NOT_REPRODUCED
    return REPRODUCED if 0.5 <= ratio <= 2.0 else PARTLY


def verdict_harmonic_counts(ours: dict[str, int], paper: dict[str, int]) -> Verdict:
    """Compare the numbers of visible harmonics per method with the paper's.

    Reproduced: same counts; partly: VMD-FK shows the most lines (the paper's point) or
    at least the same ranking; not reproduced otherwise.
    """
    if all(ours[m] == paper[m] for m in paper):
        return REPRODUCED
    best = max(ours.values())
    if ours['vmd-fk'] == best and ours['vmd-fk'] > min(ours['fk'], ours['emd-fk']):
        return PARTLY
    return NOT_REPRODUCED


def verdict_imf_selection(selected_1based: Sequence[int], paper: Sequence[int]) -> Verdict:
    """Reproduced: the same IMF numbers; partly: as many IMFs pass but others; else not."""
    if tuple(selected_1based) == tuple(paper):
        return REPRODUCED
    if len(selected_1based) == len(paper):
        return PARTLY
    return NOT_REPRODUCED


def visible_harmonics(spectrum: Any, shaft_hz: float, mesh_hz: float, f_max_hz: float,
                      min_snr: float, rel_tol: float, teeth_pinion: int = 16,
                      teeth_gear: int = 24) -> tuple[tuple[int, ...], tuple[float, ...]]:
    """Pinion-rate harmonics in ``(0, f_max_hz]`` standing ``min_snr`` over the local floor.

    Uses the pipeline's own line test (:func:`gear_diag_node.dsp.families.match_families`)
    with every harmonic up to ``f_max_hz`` searched (mesh multiples excluded).

    Returns
    -------
    (found harmonic numbers, their interpolated line frequencies in Hz)
    """
    from gear_diag_node.dsp.families import FaultFamily, ShaftSpeeds, match_families

    speeds = ShaftSpeeds(pinion_hz=shaft_hz, gear_hz=shaft_hz * teeth_pinion / teeth_gear,
                         mesh_hz=mesh_hz, teeth_pinion=teeth_pinion, teeth_gear=teeth_gear,
                         source='rpm')
    n = max(1, int(math.floor(f_max_hz / shaft_hz + 1e-9)))
    fam = FaultFamily(name='pinion', order=1.0, shaft='pinion')
    res = match_families(spectrum, [fam], speeds, max_freq_hz=f_max_hz + 1e-6,
                         n_harmonics=n, rel_tol=rel_tol, min_snr=min_snr, min_harmonics=1)
    m = res.matches[0]
    lines = tuple(m.line_hz[m.harmonics.index(k)] for k in m.found)
    return m.found, lines


# --------------------------------------------------------------------------------------------
# Computation
# --------------------------------------------------------------------------------------------

@dataclass
class Context:
    """Everything computed, for the figures and the page."""

    quick: bool
    progress: bool
    duration_s: float  # noise-free simulations (whole revolutions: 1 s = 25 at 1500 rpm)
    diag_duration_s: float  # the record diagnosed in Section 4 of the page
    out: Path
    values: dict[str, Any] = dataclasses.field(default_factory=dict)
    claims: list[dict[str, str]] = dataclasses.field(default_factory=list)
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
    ctx.values['tvms'] = out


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
    ctx.values['signals'] = out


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
    ctx.values['table2'] = {'rows': rows, 'signals': signals, 'noisy': noisy,
                            'snr_kurt_db': snr, 'noise_std': std}


def _diag_config(method: str) -> Any:
    from gear_diag_node.parameters import config_from_parameter_file

    return config_from_parameter_file(DIAG_YAML, fs_hz=FS_HZ, rpm=RPM, method=method)


def _analyse(x: np.ndarray, method: str) -> dict[str, Any]:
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
    return {'d': d, 'found': found, 'lines': lines, 'imp': imp, 'env_period_s': period,
            'order': order, 'selected_1based': sel_1based, 'guard_samples': guard,
            'band_in_span': d.band_center_hz + d.band_width_hz / 2 <= span}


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
    t2 = ctx.values['table2']
    n = int(round(ctx.diag_duration_s * FS_HZ))
    clean = t2['signals'][RPM][:n]  # deterministic: the Table 2 run at 1500 rpm
    clean_rms = rms(clean)
    snr_kurt = t2['snr_kurt_db']
    snr_rms = implied_snr_db(p[0], p[1])
    levels: dict[str, float] = {'30 dB': 30.0, '20 dB': 20.0, '10 dB': 10.0, '0 dB': 0.0,
                                'kurtosis-matched': snr_kurt, 'RMS-implied': snr_rms}
    if ctx.quick:
        levels = {k: levels[k] for k in ('kurtosis-matched',)}
    w = np.random.default_rng(SEED).standard_normal(n)
    noise = {'white': w, 'band-limited': band_limit(w, analysis_span_hz(_sim_config()), FS_HZ)}
    records: dict[tuple[str, str], dict[str, Any]] = {}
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
        rec = {'snr_db': snr, 'signal': x, 'kurtosis': kurtosis(x),
               'measured_snr_db': math.inf if key[0] == 'none' else
               20 * math.log10(clean_rms / rms(x - clean))}
        for method in ('vmd-fk', 'fk', 'emd-fk'):
            rec[method] = _analyse(x, method)
        records[key] = rec
    ctx.values['diag'] = {'records': records, 'snr_kurt_db': snr_kurt, 'snr_rms_db': snr_rms,
                          'clean_rms': clean_rms, 'main': records[MAIN],
                          'clean': records[('none', 'noise-free')],
                          'noise_std': clean_rms / 10 ** (snr_kurt / 20.0)}


# --------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------

def _plt() -> Any:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    return plt


def _save(ctx: Context, fig: Any, name: str) -> None:
    plt = _plt()
    fig.tight_layout()
    fig.savefig(ctx.out / name, dpi=100)
    plt.close(fig)
    ctx.figures[name] = name


def fig_tvms(ctx: Context) -> None:
    """Figs. 7-9, 13-14: TVMS of the five cases over one revolution."""
    plt = _plt()
    tv = ctx.values['tvms']
    fig, axes = plt.subplots(len(CASES), 1, figsize=(8.5, 9.5), sharex=True, sharey=True)
    t_ms = tv['t_s'] * 1e3
    for ax, name in zip(axes, CASES, strict=True):
        if name != 'healthy':
            ax.plot(t_ms, tv['k']['healthy'] / 1e8, color='0.65', lw=0.8, label='healthy')
        ax.plot(t_ms, tv['k'][name] / 1e8, lw=0.9, color='tab:blue', label=name)
        for tt in tv[name].get('times_s', ()):
            ax.axvline(tt * 1e3, color='tab:red', ls='--', lw=0.7)
        title = CASE_TITLE[name]
        if 'spacing_s' in tv[name]:
            t1, t2 = sorted(tv[name]['times_s'])
            y = 0.9
            ax.annotate('', xy=(t2 * 1e3, y), xytext=(t1 * 1e3, y),
                        arrowprops={'arrowstyle': '<->', 'color': 'tab:red', 'lw': 0.9})
            ax.text(t2 * 1e3 + 0.4, y, f'{tv[name]["spacing_s"] * 1e3:.2f} ms = '
                    f'{tv[name]["spacing_s"] / tv["t_m"]:.2f} t_m', color='tab:red',
                    fontsize=8, va='center')
        if name != 'healthy':
            title += f': k_m lowered by up to {tv[name]["max_drop_rel"] * 100:.0f} % (red: dips)'
        ax.set_title(title, fontsize=9)
        ax.set_ylabel('k_m (10⁸ N/m)', fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0].set_ylim(0.8, 2.25)
    axes[1].legend(fontsize=7, loc='lower right', ncol=2)
    axes[-1].set_xlabel('time (ms) at 1500 rpm: one pinion revolution '
                        f'(t_m = {tv["t_m"] * 1e3:g} ms per tooth)')
    _save(ctx, fig, 'tvms.png')


def _pitch_times_ms(ctx: Context, name: str, t_end_s: float, rpm: float = RPM) -> list[float]:
    """Return the times (ms) at which the spalled teeth of ``name`` pass the pitch point.

    These are the TVMS dips (tooth 0 entering contact at t = 0), repeated every revolution up
    to ``t_end_s``.
    """
    tv = ctx.values['tvms']
    t_rev = 60.0 / rpm
    scale = RPM / rpm
    out = []
    for rev in range(int(t_end_s / t_rev) + 2):
        for tt in tv[name].get('times_s', ()):
            t = rev * t_rev + tt * scale
            if t <= t_end_s:
                out.append(t * 1e3)
    return sorted(out)


def fig_signals(ctx: Context) -> None:
    """Figs. 10-12, 15-16: raw a_py, fault response and spectrum per case."""
    plt = _plt()
    sg = ctx.values['signals']
    t_m, shaft, mesh = sg['t_m'], sg['shaft_hz'], sg['mesh_hz']
    t_rev = 1.0 / shaft
    f = sg['freqs']
    for name in CASES:
        r = sg['res'][name]
        t = r.time_s
        n_show = int(round(2 * t_rev * FS_HZ))
        t_end = float(t[n_show - 1])
        rows = 2 if name == 'healthy' else 3
        fig, axes = plt.subplots(rows, 1, figsize=(8.5, 2.7 * rows))
        ax = axes[0]
        ax.plot(t[:n_show] * 1e3, r.a_py[:n_show], lw=0.4)
        title = f'(a) simulated a_py (noise-free), {CASE_TITLE[name]}'
        if name != 'healthy':
            top = float(np.max(np.abs(r.a_py[:n_show])))
            for x_ms in _pitch_times_ms(ctx, name, t_end):
                ax.plot(x_ms, 1.08 * top, 'v', color='tab:red', ms=5)
            e = sg[name]
            title += (f'\n▼ spalled tooth at the pitch point; largest |a_py| per mesh period: '
                      f'{e["peak_lo"]:.2f}-{e["peak_hi"]:.2f} x the median '
                      f'({e["peak_ref"]:.0f} m/s²)')
            ax.set_ylim(-1.2 * top, 1.2 * top)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel('time (ms)', fontsize=8)
        ax.set_ylabel('a_py (m/s²)', fontsize=8)
        if name != 'healthy':
            e = sg[name]
            ax = axes[1]
            y = e['resid'][:n_show]
            ax.plot(t[:n_show] * 1e3, y, lw=0.4, color='tab:purple')
            top = float(np.max(np.abs(y)))
            times = [x for x in (np.array([rev * t_rev + tt for rev in range(3)
                                           for tt in e['times_s']]) * 1e3)
                     if 0 <= x <= t_end * 1e3]
            for x_ms in times:
                ax.axvline(x_ms, color='tab:red', ls='--', lw=0.6)
            first = sorted(e['times_s'])
            if 'spacing_s' in e:
                x1, x2 = first[0] * 1e3, first[1] * 1e3
                ax.annotate('', xy=(x2, 1.1 * top), xytext=(x1, 1.1 * top),
                            arrowprops={'arrowstyle': '<->', 'color': 'tab:red', 'lw': 0.9})
                ax.text(x2 + 0.6, 1.1 * top, f'(H+1) t_m: {e["spacing_s"] * 1e3:.2f} ms = '
                        f'{e["spacing_s"] / t_m:.2f} t_m', color='tab:red', fontsize=8,
                        va='center')
            x1 = first[0] * 1e3
            ax.annotate('', xy=(x1 + e['period_s'] * 1e3, -1.1 * top), xytext=(x1, -1.1 * top),
                        arrowprops={'arrowstyle': '<->', 'color': 'tab:green', 'lw': 0.9})
            ax.text(x1 + e['period_s'] * 500, -1.1 * top, f't_s: {e["period_s"] * 1e3:.1f} ms',
                    color='tab:green', fontsize=8, ha='center', va='bottom',
                    bbox={'fc': 'white', 'ec': 'none', 'pad': 0.5})
            ax.set_ylim(-1.3 * top, 1.3 * top)
            ax.set_title('(b) fault response a_py(spalled) - a_py(healthy): impulses (red) '
                         'and their period (green)', fontsize=9)
            ax.set_xlabel('time (ms)', fontsize=8)
            ax.set_ylabel('Δa_py (m/s²)', fontsize=8)
        ax = axes[-1]
        amp = sg['spec'][name]
        sel = f <= sg['f_disp_hz']
        ax.semilogy(f[sel], np.maximum(amp[sel], 1e-9), lw=0.6)
        for n in range(1, N_SB_MAX + 1):
            ax.axvline(n * mesh, color='tab:green', lw=0.6, alpha=0.6)
        letter = 'b' if name == 'healthy' else 'c'
        if name != 'healthy':
            for fr, a in sg[name]['sidebands']:
                ax.plot(fr, a * 1.6, 'v', color='tab:red', ms=4)
            ax.set_title(f'({letter}) amplitude spectrum: mesh harmonics n·{mesh:.0f} Hz '
                         f'(green), sidebands n·{mesh:.0f} ± {shaft:.0f} Hz (▼);\nlargest '
                         f'sideband {sg[name]["sideband_max"]:.4f} m/s² at '
                         f'{sg[name]["sideband_max_hz"]:.0f} Hz', fontsize=9)
        else:
            ax.set_title(f'({letter}) amplitude spectrum: mesh harmonics (green);\nlargest '
                         f'other line below {sg["f_disp_hz"]:.0f} Hz: '
                         f'{sg["healthy_non_mesh_max"]:.1e} m/s² at '
                         f'{sg["healthy_non_mesh_hz"]:.0f} Hz'
                         + (f' (on the {sg["beat_grid_hz"]:g} Hz sampling-beat grid)'
                            if sg['healthy_line_on_beat_grid'] else ''),
                         fontsize=9)
        ax.set_ylim(1e-5, 2.0)
        ax.set_xlabel('frequency (Hz)', fontsize=8)
        ax.set_ylabel('amplitude (m/s²)', fontsize=8)
        for a in axes:
            a.tick_params(labelsize=7)
        _save(ctx, fig, f'signal_{name}.png')


def fig_sidebands(ctx: Context) -> None:
    """Sideband maxima and ratios against H = 0, ours, paper and two-impulse prediction."""
    plt = _plt()
    sg = ctx.values['signals']
    z = sg['z']
    names = ['single', 'H0', 'H1', 'H2']
    ref = sg['H0']['sideband_max']
    ours = [sg[n]['sideband_max'] / ref for n in names]
    paper = [math.nan] + [PAPER['sideband_max'][n] / PAPER['sideband_max']['H0']
                          for n in names[1:]]
    g0 = two_impulse_gain(0, z)
    kin = [1.0 / g0] + [two_impulse_gain(h, z) / g0 for h in (0, 1, 2)]
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 3.6))
    ax = axes[0]
    x = np.arange(len(names))
    ax.bar(x - 0.2, ours, 0.4, label=f'ours (n = 1..{N_SB_MAX})')
    ax.bar(x + 0.2, paper, 0.4, label='paper (Figs. 12b, 15b, 16b)')
    ax.plot(x, kin, 'k_', ms=22, mew=2, label='two equal impulses: 2|cos(π(H+1)/z)|')
    ax.set_xticks(x, names)
    ax.set_ylabel('largest sideband / that of H0')
    ax.set_ylim(0, 1.35)
    ax.set_title('(a) largest n·f_m ± f_s line, relative to H = 0 (units cancel)', fontsize=9)
    ax.legend(fontsize=7, loc='upper right')
    ax = axes[1]
    n = np.arange(1, N_SB_PLOT + 1)
    colors = {'single': 'tab:blue', 'H1': 'tab:green', 'H2': 'tab:red'}
    h0 = np.asarray(sg['H0']['sb_per_n'])
    for name, k in zip(('single', 'H1', 'H2'), (kin[0], kin[2], kin[3]), strict=True):
        ax.plot(n, np.asarray(sg[name]['sb_per_n']) / h0, 'o-', ms=3, color=colors[name],
                label=f'{name} / H0')
        ax.axhline(k, color=colors[name], ls=':', lw=0.9)
    for name in ('H1', 'H2'):
        ax.axhline(PAPER['sideband_max'][name] / PAPER['sideband_max']['H0'],
                   color=colors[name], ls='--', lw=0.9, alpha=0.6)
    ax.set_xlabel('mesh harmonic n')
    ax.set_ylabel('sideband ratio')
    ax.set_ylim(0, 1.1)
    ax.set_title('(b) per mesh harmonic; dotted: two-impulse prediction, dashed: paper',
                 fontsize=9)
    ax.legend(fontsize=7, loc='lower right', ncol=3)
    _save(ctx, fig, 'sidebands.png')


def fig_table2(ctx: Context) -> None:
    """Table 2 as curves over speed, and the simulated a_py at the three speeds (cf. Fig. 17)."""
    plt = _plt()
    t2 = ctx.values['table2']
    rows, noisy = t2['rows'], t2['noisy']
    fig, axes = plt.subplots(1, 3, figsize=(10.5, 3.4))
    rpm = np.array(SPEEDS_RPM)
    for j, (ax, label) in enumerate(zip(axes, ('RMS', 'kurtosis', 'S_a'), strict=True)):
        series = {'ours, noise-free': [rows[r][j] for r in SPEEDS_RPM],
                  'ours + noise': [noisy[r][j] for r in SPEEDS_RPM],
                  'paper SIM': [PAPER['table2'][r][2 * j] for r in SPEEDS_RPM],
                  'paper EXPM': [PAPER['table2'][r][2 * j + 1] for r in SPEEDS_RPM]}
        if j == 0:  # units differ (~100x): compare the shape, normalised to 1500 rpm
            series = {k: np.asarray(v) / v[0] for k, v in series.items()}
            label = 'RMS / RMS at 1500 rpm'
        for (k, v), st in zip(series.items(), ('o-', 'o--', 's-', '^:'), strict=True):
            ax.plot(rpm, v, st, label=k, color={'o-': 'tab:blue', 'o--': 'tab:cyan',
                                                's-': 'tab:orange', '^:': 'tab:green'}[st])
        ax.set_xlabel('pinion speed (rpm)')
        ax.set_title(label + (' (Eq. 15)' if j == 0 else ' (Eq. 16)' if j == 1 else
                              ' (Eq. 17)'), fontsize=9)
        ax.set_xticks(rpm)
    axes[0].legend(fontsize=7)
    fig.suptitle(f'Table 2, H = 0; "ours + noise": white noise of {t2["noise_std"]:.0f} m/s² '
                 f'(SNR {t2["snr_kurt_db"]:.1f} dB at 1500 rpm, matched to the EXPM kurtosis '
                 'there) at every speed', fontsize=9)
    _save(ctx, fig, 'table2.png')

    sig = t2['signals']
    fig, axes = plt.subplots(3, 1, figsize=(8.5, 6.5), sharex=True)
    for ax, r in zip(axes, SPEEDS_RPM, strict=True):
        n = int(round(0.08 * FS_HZ))
        y = sig[r][:n]
        ax.plot(np.arange(n) / FS_HZ * 1e3, y, lw=0.4)
        top = float(np.max(np.abs(y)))
        for x_ms in _pitch_times_ms(ctx, 'H0', 0.08, rpm=r):
            ax.plot(x_ms, 1.1 * top, 'v', color='tab:red', ms=4)
        ax.set_ylim(-1.25 * top, 1.25 * top)
        ax.set_title(f'simulated a_py, H = 0, {r:.0f} rpm (cf. Fig. 17, experimental); '
                     f'▼ spalled tooth at the pitch point; kurtosis {rows[r][1]:.2f}',
                     fontsize=9)
        ax.set_ylabel('a_py (m/s²)', fontsize=8)
        ax.tick_params(labelsize=7)
    axes[-1].set_xlabel('time (ms)')
    _save(ctx, fig, 'speeds.png')


def _record_title(rec: dict[str, Any], key: tuple[str, str]) -> str:
    if key[0] == 'none':
        return 'noise-free'
    return f'{key[0]} noise, SNR {rec["snr_db"]:.1f} dB (kurtosis {rec["kurtosis"]:.2f})'


def fig_diagnosis(ctx: Context) -> None:
    """Figs. 19-24 for the noise-free and the main noisy record."""
    plt = _plt()
    dg = ctx.values['diag']
    main, clean = dg['main'], dg['clean']
    pairs = ((('none', 'noise-free'), clean), (MAIN, main))
    x = main['signal']
    t = np.arange(x.shape[0]) / FS_HZ
    v = main['vmd-fk']
    d = v['d']
    order = v['order']
    alpha = _diag_config('vmd-fk').vmd_alpha
    fig, axes = plt.subplots(len(order) + 1, 1, figsize=(8.5, 1.15 * (len(order) + 1)),
                             sharex=True)
    axes[0].plot(t, x, lw=0.3, color='k')
    axes[0].set_ylabel('signal\n(m/s²)', rotation=0, ha='right', va='center', fontsize=7)
    for row, i in enumerate(order, start=1):
        axes[row].plot(t, d.modes[i], lw=0.3)
        axes[row].set_ylabel(f'IMF{row}, m/s²\n{d.modes_center_hz[i] / 1e3:.1f} kHz',
                             rotation=0, ha='right', va='center', fontsize=7)
    for ax in axes:
        ax.tick_params(labelsize=6)
    axes[0].set_title(f'VMD (K = {d.modes.shape[0]}, alpha = {alpha:g}, tau = 0) of the H = 0 '
                      f'record plus {_record_title(main, MAIN)}\n(cf. Fig. 19); IMFs '
                      'numbered by centre frequency', fontsize=9)
    axes[-1].set_xlabel('time (s)')
    _save(ctx, fig, 'vmd_modes.png')

    fig, axes = plt.subplots(1, 2, figsize=(10.5, 3.4))
    thr = _diag_config('vmd-fk').corr_threshold
    for ax, method in zip(axes, ('vmd-fk', 'emd-fk'), strict=True):
        for off, (key, rec), color in zip((-0.2, 0.2), pairs, ('tab:blue', 'tab:orange'),
                                          strict=True):
            a = rec[method]
            rr = np.asarray(a['d'].imf_correlations)[a['order']]
            sel = set(a['selected_1based'])
            xs = np.arange(1, rr.shape[0] + 1) + off
            ax.bar(xs, rr, 0.4, color=color, label=f'{_record_title(rec, key)}: summed '
                   f'{sorted(sel)}', edgecolor=['k' if i + 1 in sel else color
                                                for i in range(rr.shape[0])], linewidth=1.5)
        ax.axhline(thr, color='k', ls='--', lw=0.8)
        ax.set_xlabel('IMF' + (' (by centre frequency)' if method == 'vmd-fk' else
                               ' (extraction order)'))
        ax.set_ylabel('correlation with the signal')
        ax.set_ylim(0, 1.15)
        ax.set_title(f'{method.upper()}: black edge = IMFs summed, dashed = {thr:g}'
                     + (' (cf. Fig. 20)' if method == 'vmd-fk' else ''), fontsize=9)
        ax.legend(fontsize=6.5, loc='upper right')
    _save(ctx, fig, 'imf_correlations.png')

    span = analysis_span_hz(_sim_config())
    fig, axes = plt.subplots(2, 1, figsize=(8.5, 7.2))
    for ax, (key, rec) in zip(axes, pairs, strict=True):
        dd = rec['vmd-fk']['d']
        kg = dd.kurtogram
        min_bw = _diag_config('vmd-fk').fk_min_bandwidth_hz
        min_bw = dd.mesh_hz if min_bw is None else min_bw
        nrow = kg.kurtogram.shape[0]
        im = ax.imshow(kg.kurtogram, aspect='auto', origin='upper', cmap='viridis',
                       extent=(0, FS_HZ / 2e3, nrow - 0.5, -0.5), interpolation='nearest')
        for r_i, bw in enumerate(kg.bandwidths_hz):
            if bw < min_bw:
                ax.axhspan(r_i - 0.5, r_i + 0.5, color='white', alpha=0.55, lw=0)
        ax.axvline(span / 1e3, color='white', ls='--', lw=1.0)
        ax.text(span / 1e3, -0.4, f' span {span / 1e3:.1f} kHz', color='white', fontsize=7,
                va='top')
        r_b = kg.best_row
        c, bw = kg.center_hz / 1e3, kg.bandwidth_hz / 1e3
        ax.add_patch(plt.Rectangle((c - bw / 2, r_b - 0.5), bw, 1.0, fill=False, ec='red',
                                   lw=1.5))
        r_p = int(np.argmin(np.abs(kg.bandwidths_hz - PAPER['fk_bandwidth_hz'])))
        cp, bwp = PAPER['fk_center_hz'] / 1e3, PAPER['fk_bandwidth_hz'] / 1e3
        ax.add_patch(plt.Rectangle((cp - bwp / 2, r_p - 0.5), bwp, 1.0, fill=False,
                                   ec='orange', lw=1.5, ls='--'))
        ax.set_yticks(np.arange(kg.levels.shape[0]))
        ax.set_yticklabels([f'{lv:.1f}' for lv in kg.levels], fontsize=6)
        ax.set_xlabel('frequency (kHz)', fontsize=8)
        ax.set_ylabel('level', fontsize=8)
        ax.set_title(f'VMD reconstruction, {_record_title(rec, key)}: selected (red) '
                     f'{kg.center_hz:.0f} Hz, {kg.bandwidth_hz:.0f} Hz wide, SK '
                     f'{kg.kurtosis:.2f};\npaper (orange, Fig. 21) {PAPER["fk_center_hz"]:.0f} '
                     f'Hz, {PAPER["fk_bandwidth_hz"]:.0f} Hz; pale rows: narrower than '
                     f'{min_bw:.0f} Hz, not allowed', fontsize=8)
        cb = fig.colorbar(im, ax=ax)
        cb.set_label('spectral kurtosis', fontsize=8)
    _save(ctx, fig, 'kurtogram.png')

    fig, axes = plt.subplots(2, 1, figsize=(8.5, 5.8))
    t_rev = 1.0 / d.shaft_hz
    for ax, (key, rec) in zip(axes, pairs, strict=True):
        a = rec['vmd-fk']
        dd = a['d']
        i0 = int(round(min(0.1, 0.4 * ctx.diag_duration_s) * FS_HZ))
        n = int(round(2 * t_rev * FS_HZ))
        tt = t[i0:i0 + n] * 1e3
        ax.plot(tt, dd.filtered[i0:i0 + n], lw=0.4, label='band-passed')
        ax.plot(tt, dd.envelope[i0:i0 + n], lw=0.7, color='tab:red', label='envelope')
        top = float(np.max(np.abs(dd.filtered[i0:i0 + n])))
        for x_ms in _pitch_times_ms(ctx, 'H0', float(t[i0 + n - 1])):
            if x_ms >= tt[0]:
                ax.plot(x_ms, 1.1 * top, 'v', color='k', ms=4)
        ax.set_ylim(-1.25 * top, 1.25 * top)
        imp = a['imp']
        ax.set_title(f'VMD-FK, {_record_title(rec, key)}: band {dd.band_center_hz:.0f} ± '
                     f'{dd.band_width_hz / 2:.0f} Hz; envelope period {a["env_period_s"]:.4f} s;'
                     f' impulses per revolution: {imp.kind}'
                     + (f', {imp.impulse_interval_s * 1e3:.2f} ms apart'
                        if imp.kind == 'double' else '') + '\n▼ spalled tooth at the pitch '
                     'point (cf. Fig. 22a)', fontsize=8)
        ax.set_ylabel('m/s²', fontsize=8)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=7, loc='lower right')
    axes[-1].set_xlabel('time (ms)')
    _save(ctx, fig, 'vmd_fk.png')

    fig, axes = plt.subplots(3, 2, figsize=(11, 7.8))
    for col, (key, rec) in enumerate(pairs):
        for row, method in enumerate(('vmd-fk', 'fk', 'emd-fk')):
            _envelope_panel(axes[row, col], rec[method], d.shaft_hz,
                            f'{method.upper()} (cf. {METHOD_FIG[method]}), '
                            f'{_record_title(rec, key)}')
    _save(ctx, fig, 'envelope_spectra.png')


def _envelope_panel(ax: Any, a: dict[str, Any], shaft_hz: float, title: str) -> None:
    d = a['d']
    f, amp = d.spectrum.freqs_hz, d.spectrum.amplitude
    f_max = PAPER['envelope_range_hz']
    sel = (f > 0) & (f <= f_max)
    ax.plot(f[sel], amp[sel], lw=0.7)
    scale = sel & (f >= 0.5 * shaft_hz)  # the DC remainder of the envelope would set the scale
    top = float(amp[scale].max()) if scale.any() else 1.0
    for k in range(1, int(f_max / shaft_hz) + 1):
        found = k in a['found']
        ax.axvline(k * shaft_hz, color='tab:red', ls='--', lw=0.6 if found else 0.4,
                   alpha=0.9 if found else 0.15)
        if found:
            ax.plot(k * shaft_hz, 1.08 * top, 'v', color='tab:red', ms=4)
    ax.set_ylim(0, 1.18 * top)
    ax.set_title(f'{title}\nband {d.band_center_hz:.0f} / {d.band_width_hz:.0f} Hz; '
                 f'▼ pinion harmonics >= {_diag_config(d.method).min_line_snr:g}x floor: '
                 f'{len(a["found"])}; detected: {"yes" if d.fault_detected else "no"}'
                 + (f', H = {d.h_estimate}' if d.h_estimate is not None else ''), fontsize=7.5)
    ax.set_xlabel('frequency (Hz)', fontsize=7)
    ax.set_ylabel('envelope (m/s²)', fontsize=7)
    ax.tick_params(labelsize=6.5)


# --------------------------------------------------------------------------------------------
# Claims
# --------------------------------------------------------------------------------------------

def build_claims(ctx: Context) -> None:
    """Check every quantitative claim of the paper against our numbers."""
    tv, sg, t2, dg = (ctx.values[k] for k in ('tvms', 'signals', 'table2', 'diag'))
    t_m = sg['t_m']
    z = sg['z']
    # Kinematics (Sec. 4.1)
    f_s, f_m = sg['shaft_hz'], sg['mesh_hz']
    ok = (abs(f_s - PAPER['shaft_hz']) <= 1e-9 * f_s and abs(f_m - PAPER['mesh_hz']) <= 1e-9 * f_m)
    _claim(ctx, 'n = 1500 rpm: f_s = 25 Hz, t_s = 0.04 s, f_m = 400 Hz, t_m = 0.0025 s '
           '(Sec. 4.1)', f'{PAPER["shaft_hz"]:g} Hz, {PAPER["impulse_period_s"]:g} s, '
           f'{PAPER["mesh_hz"]:g} Hz, {PAPER["impulse_spacing_s"]["H0"]:g} s',
           f'{f_s:g} Hz, {1 / f_s:g} s, {f_m:g} Hz, {t_m:g} s (z_p = {z})',
           REPRODUCED if ok else NOT_REPRODUCED, 'kinematics')
    # Stiffness (Figs. 7-9, 13-14)
    n_dips = {name: len(tv[name].get('times_s', ())) for name in CASES}
    n_spalled = {name: len(CASES[name]) for name in CASES}
    _claim(ctx, 'TVMS drops once per revolution per spalled tooth (Figs. 7b-9b)',
           'healthy 0, single 1, double 2', ', '.join(f'{k} {v}' for k, v in n_dips.items()),
           REPRODUCED if n_dips == n_spalled and all(
               tv[nm]['max_drop_rel'] > 0.01 for nm in CASES if nm != 'healthy')
           else NOT_REPRODUCED,
           f'dip depth {tv["single"]["max_drop_rel"] * 100:.0f} % with the loaded-width '
           'spall model (Eqs. 8-10 alone: ~2 %, docs/model.md)')
    for name in ('H0', 'H1', 'H2'):
        h = int(name[1])
        s = tv[name]['spacing_s']
        _claim(ctx, f'TVMS: the two reductions {h + 1} t_m apart, {name} (Fig. '
               f'{ {0: 9, 1: 13, 2: 14}[h]}b)', f'{(h + 1) * t_m * 1e3:.1f} ms (figure)',
               f'{s * 1e3:.3f} ms ({s / t_m:.2f} t_m)',
               verdict_spacing(s, PAPER['impulse_spacing_s'][name], t_m),
               'geometry: each spalled tooth lowers k_m at its own pitch-point passage')
    # Healthy spectrum (Fig. 10)
    rel = sg['healthy_non_mesh_max'] / sg['healthy_mesh_max']
    rel_c = sg['control_non_mesh_max'] / sg['control_mesh_max']
    lim = TOL['healthy_non_mesh_rel']
    _claim(ctx, 'healthy: only the mesh frequency and its harmonics (Fig. 10b)',
           'TMF 400 Hz and multiples',
           f'0-{sg["f_disp_hz"]:.0f} Hz: largest other line {_db(rel)} re the largest mesh '
           f'line ({sg["healthy_non_mesh_max"]:.1e} m/s² at {sg["healthy_non_mesh_hz"]:.0f} '
           f'Hz, {"on" if sg["healthy_line_on_beat_grid"] else "off"} the '
           f'{sg["beat_grid_hz"]:g} Hz grid); control run at {FS_CONTROL_HZ:g} Hz '
           f'({sg["control_samples_per_mesh"]:g} samples per t_m): {_db(rel_c)}',
           REPRODUCED if rel < lim else PARTLY if rel_c < lim else NOT_REPRODUCED,
           f'partly = physics right, sampled output not: at {FS_HZ:g} Hz t_m is '
           f'{sg["samples_per_mesh"]:g} samples, the sampling pattern of the stiffness jumps '
           f'repeats every {sg["beat_samples"]} samples ({sg["beat_grid_hz"]:g} Hz) '
           f'and leaves lines the anti-alias filter does not remove (model library: '
           f'antialias.py); they vanish with a whole number of samples per t_m. Verdict '
           f'threshold {_db(lim)}')
    # Impulse period (Fig. 11)
    per = sg['single']['period_s']
    _claim(ctx, 'single spall: impulse period = pinion period (Fig. 11a)',
           f'{PAPER["impulse_period_s"]} s', f'{per:.4f} s (autocorrelation of the fault '
           'response energy)',
           REPRODUCED if abs(per - PAPER['impulse_period_s'])
           <= TOL['period_rel'] * PAPER['impulse_period_s'] else NOT_REPRODUCED,
           'kinematics')
    # Sidebands spaced by f_s (Fig. 11b)
    e1 = sg['single']
    sb_ratio = e1['sideband_max'] / max(sg['healthy_sideband_max'], 1e-300)
    above_art = e1['sideband_max'] / max(e1['off_grid_max'], 1e-300)
    _claim(ctx, 'spall: sidebands spaced by the pinion rate around the mesh harmonics '
           '(Fig. 11b)', f'{PAPER["shaft_hz"]:.0f} Hz around the {PAPER["mesh_hz"]:.0f} Hz '
           'harmonics', f'n·400 ± 25 Hz lines {_fmt_ratio(sb_ratio)} the healthy level; the '
           f'largest ({e1["sideband_max"]:.4f} m/s² at {e1["sideband_max_hz"]:.0f} Hz) is '
           f'{above_art:.1f}x the largest line off the 25 Hz grid below '
           f'{sg["f_disp_hz"]:.0f} Hz',
           REPRODUCED if sb_ratio >= TOL['sideband_over_healthy'] and above_art > 1
           else PARTLY if sb_ratio >= TOL['sideband_over_healthy'] else NOT_REPRODUCED,
           'kinematics (a once-per-revolution change of k_m); the off-grid lines are the '
           f'{sg["beat_grid_hz"]:g} Hz sampling artefact mixed with the 25 Hz fault')
    # Impulse spacing (Figs. 12, 15, 16)
    for name in ('H0', 'H1', 'H2'):
        h = int(name[1])
        s = sg[name]['spacing_s']
        fig = {0: '12', 1: '15', 2: '16'}[h]
        _claim(ctx, f'{name}: two impulses per revolution, (H+1) t_m apart (Fig. {fig}a)',
               f'{PAPER["impulse_spacing_s"][name] * 1e3:.1f} ms',
               f'{s * 1e3:.3f} ms ({s / t_m:.2f} t_m); second/first energy '
               f'{sg[name]["second_over_first"]:.2f}',
               verdict_spacing(s, PAPER['impulse_spacing_s'][name], t_m),
               'measured on the fault response (spalled minus healthy run, same start angle)')
    e0 = sg['H0']
    hi, lo = e0['peak_hi'], e0['peak_lo']
    summ = tv['summary']
    jump = summ.double_zone_mean_n_per_m / summ.single_zone_mean_n_per_m - 1.0
    _claim(ctx, 'impulses visible in the raw simulated signal (Figs. 11a, 12a)',
           'spikes once/twice per revolution (figure)',
           f'largest |a_py| per mesh period, H0: {lo:.2f}-{hi:.2f} x the median '
           f'({e0["peak_ref"]:.0f} m/s²): the spall lowers the next mesh-entry peak, it '
           'adds no spike',
           REPRODUCED if hi >= TOL['spike_ratio'] else
           PARTLY if max(hi - 1, 1 - lo) >= TOL['visible_change'] else NOT_REPRODUCED,
           'our raw a_py is dominated by the mesh-entry ringing of every tooth (k_m jumps by '
           f'{jump * 100:.0f} % there, the spall lowers it by '
           f'{tv["single"]["max_drop_rel"] * 100:.0f} %); the paper does not say how its TVMS '
           f'transitions were smoothed. Rule: spike >= {TOL["spike_ratio"]:g}x = reproduced, '
           f'a change >= {TOL["visible_change"] * 100:g} % = partly')
    # Sideband amplitudes (Figs. 12b, 15b, 16b)
    names = ('H0', 'H1', 'H2')
    ours = [sg[n]['sideband_max'] for n in names]
    pap = [PAPER['sideband_max'][n] for n in names]
    per_n = np.array([sg[n]['sb_per_n'] for n in names])
    n_ordered = int(np.sum((per_n[0] > per_n[1]) & (per_n[1] > per_n[2])))
    v_max = verdict_order(ours, pap)
    _claim(ctx, 'max sideband amplitude H = 0 > 1 > 2 (Figs. 12b, 15b, 16b)',
           ', '.join(f'{v:.3f}' for v in pap) + ' (unit not stated)',
           ', '.join(f'{v:.4f}' for v in ours) + f' m/s² (n = 1..{N_SB_MAX}); the order holds '
           f'at {n_ordered} of {N_SB_PLOT} mesh harmonics',
           v_max if v_max == NOT_REPRODUCED or n_ordered == N_SB_PLOT else PARTLY,
           'the order follows from kinematics: two equal impulses (H+1) t_m apart give the '
           '±f_s lines 2|cos(π(H+1)/z)| x one impulse')
    kin = [two_impulse_gain(h, z) / two_impulse_gain(0, z) for h in (1, 2)]
    _claim(ctx, 'sideband ratios H1/H0, H2/H0 (Figs. 12b, 15b, 16b)',
           f'{pap[1] / pap[0]:.2f}, {pap[2] / pap[0]:.2f}',
           f'{ours[1] / ours[0]:.2f}, {ours[2] / ours[0]:.2f} (two-impulse prediction '
           f'{kin[0]:.2f}, {kin[1]:.2f})',
           _worst(verdict_value(ours[1] / ours[0], pap[1] / pap[0]),
                  verdict_value(ours[2] / ours[0], pap[2] / pap[0])),
           'ours follow the linear two-impulse prediction; the paper\'s fall faster than any '
           'superposition of two equal spalls allows (its spectra may be of a different range '
           'or window, not stated)')
    g = two_impulse_gain(0, z)
    _claim(ctx, 'double-spall sidebands higher than single-spall (Figs. 11b, 12b)',
           'higher (figure)', f'{ours[0]:.4f} vs {e1["sideband_max"]:.4f} m/s² '
           f'(x{ours[0] / e1["sideband_max"]:.2f}; two-impulse prediction x{g:.2f})',
           REPRODUCED if ours[0] > e1['sideband_max'] else NOT_REPRODUCED,
           'two once-per-revolution events t_m apart add nearly in phase at ±f_s')
    # Table 2
    rows, noisy = t2['rows'], t2['noisy']
    cols = {'RMS': 0, 'kurtosis': 1, 'S_a': 2}
    expected = {'RMS': 'rises', 'kurtosis': 'falls', 'S_a': 'falls'}
    for label, j in cols.items():
        ours_v = [rows[r][j] for r in SPEEDS_RPM]
        pap_v = [PAPER['table2'][r][2 * j] for r in SPEEDS_RPM]
        _claim(ctx, f'Table 2: {label} {expected[label]} with speed (SIM)',
               ' → '.join(f'{v:g}' for v in pap_v),
               ' → '.join(f'{v:.3g}' for v in ours_v) + f' ({trend(ours_v)})',
               verdict_trend(ours_v, expected[label]),
               f'noise-free H = 0 runs, {ctx.duration_s:g} s each')
    ours_v = [rows[r][0] for r in SPEEDS_RPM]
    pap_v = [PAPER['table2'][r][0] for r in SPEEDS_RPM]
    o = [v / ours_v[0] for v in ours_v[1:]]
    p = [v / pap_v[0] for v in pap_v[1:]]
    _claim(ctx, 'Table 2: RMS values (SIM)', ', '.join(f'{v:g}' for v in pap_v)
           + ' (unit not stated)', ', '.join(f'{v:.1f}' for v in ours_v)
           + f' m/s² ({ours_v[0] / pap_v[0]:.0f}x at 1500 rpm)',
           _worst(*(verdict_value(a, b) for a, b in zip(ours_v, pap_v, strict=True))),
           'with Table 1 masses and a stepwise TVMS, the k_m jumps (~1e8 N/m under 695 N) '
           'give mesh-entry transients of hundreds of m/s² on the 0.676 kg pinion '
           '(docs/model.md); the paper states neither unit nor filtering')
    _claim(ctx, 'Table 2: RMS ratios 3000/1500 and 4500/1500 rpm (SIM)',
           f'{p[0]:.2f}, {p[1]:.2f}', f'{o[0]:.2f}, {o[1]:.2f}',
           _worst(*(verdict_value(a, b) for a, b in zip(o, p, strict=True))),
           'the paper does not explain its 8.6x step from 3000 to 4500 rpm; nothing in our '
           'model (modes in docs/model.md) produces one')
    for label in ('kurtosis', 'S_a'):
        j = cols[label]
        ours_v = [rows[r][j] for r in SPEEDS_RPM]
        pap_v = [PAPER['table2'][r][2 * j] for r in SPEEDS_RPM]
        vs = [verdict_value(a, b) for a, b in zip(ours_v, pap_v, strict=True)]
        _claim(ctx, f'Table 2: {label} values at 1500/3000/4500 rpm (SIM)',
               ', '.join(f'{v:g}' for v in pap_v),
               ', '.join(f'{v:.3f}' for v in ours_v) + ' (' + ', '.join(vs) + ')',
               _worst(*vs), 'dimensionless; depends on the mesh damping (ζ = 0.07, not '
               'given) and the TVMS transition shape')
    k_c = [rows[r][1] for r in SPEEDS_RPM]
    s_c = [rows[r][2] for r in SPEEDS_RPM]
    k_e = [PAPER['table2'][r][3] for r in SPEEDS_RPM]
    s_e = [PAPER['table2'][r][5] for r in SPEEDS_RPM]
    max_at_low = int(np.argmax(k_c)) == 0 and int(np.argmax(s_c)) == 0
    _claim(ctx, 'kurtosis and S_a largest at 1500 rpm, SIM and EXPM (Sec. 4.3)',
           f'SIM {PAPER["table2"][RPM][2]:g} / {PAPER["table2"][RPM][4]:g}, EXPM '
           f'{k_e[0]:g} / {s_e[0]:g} at 1500 rpm',
           f'noise-free: argmax at {SPEEDS_RPM[int(np.argmax(k_c))]:.0f} / '
           f'{SPEEDS_RPM[int(np.argmax(s_c))]:.0f} rpm',
           REPRODUCED if max_at_low else NOT_REPRODUCED, 'noise-free runs')
    # EXPM columns: the model plus one sensor noise level (fitted at 1500 rpm only)
    snr = t2['snr_kurt_db']
    k_n = [noisy[r][1] for r in SPEEDS_RPM]
    s_n = [noisy[r][2] for r in SPEEDS_RPM]
    r_n = [noisy[r][0] for r in SPEEDS_RPM]
    r_e = [PAPER['table2'][r][1] for r in SPEEDS_RPM]
    fit_note = (f'ours + white noise of {t2["noise_std"]:.0f} m/s² at every speed, its level '
                f'set so that the kurtosis at 1500 rpm is the EXPM one (SNR {snr:.1f} dB); '
                'nothing else fitted')
    _claim(ctx, 'Table 2: RMS rises with speed (EXPM)',
           ' → '.join(f'{v:g}' for v in r_e) + f' (ratios {r_e[1] / r_e[0]:.2f}, '
           f'{r_e[2] / r_e[0]:.2f})', ' → '.join(f'{v:.0f}' for v in r_n)
           + f' m/s² (ratios {r_n[1] / r_n[0]:.2f}, {r_n[2] / r_n[0]:.2f})',
           verdict_trend(r_n, 'rises'), fit_note)
    rise = [k_n[2] > k_n[1], s_n[2] > s_n[1]]
    _claim(ctx, 'kurtosis and S_a rise again from 3000 to 4500 rpm (EXPM, Sec. 4.3)',
           f'kurtosis {k_e[1]:g} → {k_e[2]:g}, S_a {s_e[1]:g} → {s_e[2]:g}',
           f'kurtosis {k_n[1]:.3f} → {k_n[2]:.3f}, S_a {s_n[1]:.3f} → {s_n[2]:.3f}',
           REPRODUCED if all(rise) else PARTLY if any(rise) else NOT_REPRODUCED,
           'the paper blames the vibration of the whole rig at high speed, which the model '
           'does not have; ' + fit_note)
    vs = [verdict_value(a, b) for a, b in zip(k_n[1:] + s_n, k_e[1:] + s_e, strict=True)]
    _claim(ctx, 'Table 2 EXPM kurtosis (3000, 4500 rpm) and S_a (all speeds)',
           f'kurtosis {k_e[1]:g}, {k_e[2]:g}; S_a {", ".join(f"{v:g}" for v in s_e)}',
           f'kurtosis {k_n[1]:.3f}, {k_n[2]:.3f}; S_a {", ".join(f"{v:.3f}" for v in s_n)} '
           f'(kurtosis at 1500 rpm {k_n[0]:.3f}: fitted)', _worst(*vs),
           'Gaussian noise pulls both towards 3 and π, so agreement here says little'
           + ''.join(f'; EXPM kurtosis {k:g} < 3 at {r:.0f} rpm is below what any added '
                     'Gaussian noise can give' for k, r in zip(k_e, SPEEDS_RPM, strict=True)
                     if k < 3.0) + '; ' + fit_note)
    # Section 5
    main, clean = dg['main'], dg['clean']
    where = f'H = 0 record + white noise, SNR {dg["snr_kurt_db"]:.1f} dB'
    v = main['vmd-fk']
    vc = clean['vmd-fk']
    sel = v['selected_1based']
    thr = PAPER['corr_threshold']
    n_pass = sum(r > thr for r in v['d'].imf_correlations)
    n_pass_c = sum(r > thr for r in vc['d'].imf_correlations)
    _claim(ctx, 'only IMF2 has correlation > 0.6 (Fig. 20)', 'IMF2 only',
           f'{n_pass} IMF(s) pass, max {max(v["d"].imf_correlations):.3f}; summed IMF'
           f'{list(sel)} (best alone); noise-free: {n_pass_c} pass, max '
           f'{max(vc["d"].imf_correlations):.3f}',
           verdict_imf_selection(sel if n_pass else (), PAPER['imfs_above']),
           f'{where}; with K = 7 the signal energy spreads over several modes, so no mode '
           'alone correlates > 0.6 with the whole signal')
    d = v['d']
    dc = vc['d']
    _claim(ctx, 'FK band of the reconstruction (Fig. 21)',
           f'{PAPER["fk_center_hz"]:.0f} Hz centre, {PAPER["fk_bandwidth_hz"]:.0f} Hz wide',
           f'{d.band_center_hz:.0f} Hz, {d.band_width_hz:.0f} Hz wide (SK '
           f'{d.band_kurtosis:.2f}); noise-free {dc.band_center_hz:.0f} Hz, '
           f'{dc.band_width_hz:.0f} Hz (SK {dc.band_kurtosis:.2f})',
           verdict_band(d.band_center_hz, d.band_width_hz, PAPER['fk_center_hz'],
                        PAPER['fk_bandwidth_hz']),
           f'{where}. Their band is set by their rig (pedestal resonances, sensor); our a_py '
           'has no transfer path (the paper gives none). ' + _clean_band_note(dc, sg))
    per = v['env_period_s']
    per_c = vc['env_period_s']
    _claim(ctx, 'VMD-FK filtered signal: impulse period = pinion period (Fig. 22a)',
           f'{PAPER["impulse_period_s"]} s',
           f'{per:.4f} s; noise-free {per_c:.4f} s (envelope autocorrelation)',
           _period_verdict(per), f'{where}; the autocorrelation of the envelope energy can '
           'show the once-per-revolution modulation where the pipeline\'s impulse test '
           '(next row) finds no impulse')
    imp, imp_c = v['imp'], vc['imp']
    sp = imp.impulse_interval_s if imp.kind == 'double' else math.nan
    _claim(ctx, 'VMD-FK: two impulses per revolution about t_m apart (Fig. 22a)',
           f'~{t_m * 1e3:.1f} ms', f'{_imp_text(imp)}; noise-free {_imp_text(imp_c)}',
           verdict_spacing(sp, t_m, t_m) if imp.kind == 'double' else NOT_REPRODUCED,
           f'{where}; synchronous average of the envelope (gear_diag_node.dsp.impulses)')
    counts = {m: len(main[m]['found']) for m in ('vmd-fk', 'fk', 'emd-fk')}
    counts_c = {m: len(clean[m]['found']) for m in ('vmd-fk', 'fk', 'emd-fk')}
    _claim(ctx, 'pinion harmonics visible in 0-500 Hz: VMD-FK 5, FK 1, EMD-FK 2 '
           '(Figs. 22b-24)', ', '.join(f'{m} {n}' for m, n in
                                      PAPER['harmonics_visible'].items()),
           ', '.join(f'{m} {n}' for m, n in counts.items()) + '; noise-free '
           + ', '.join(f'{m} {n}' for m, n in counts_c.items()),
           verdict_harmonic_counts(counts, PAPER['harmonics_visible']),
           f'{where}; lines >= {_diag_config("fk").min_line_snr:g}x the local median floor '
           '(the pipeline\'s own test)')
    lines = v['lines']
    dev_p = max(abs(fl / (k * PAPER['shaft_hz']) - 1) for k, fl in
                enumerate(PAPER['vmd_fk_lines_hz'], start=1))
    want = set(range(1, len(PAPER['vmd_fk_lines_hz']) + 1))
    got = set(v['found']) & want
    _claim(ctx, 'VMD-FK lines at pinion harmonics 1-5 (Fig. 22b)',
           ', '.join(f'{f:g}' for f in PAPER['vmd_fk_lines_hz']) + f' Hz (up to '
           f'{dev_p * 100:.1f} % off k·25 Hz)',
           (', '.join(f'{f:.2f}' for f in lines) + ' Hz') if lines else 'none found',
           REPRODUCED if got == want else PARTLY if got else NOT_REPRODUCED,
           f'{where}; our rig runs at exactly 25 Hz, theirs evidently did not')
    det = {m: main[m]['d'].fault_detected for m in ('vmd-fk', 'fk', 'emd-fk')}
    sweep = {m: sum(rec[m]['d'].fault_detected and rec[m]['band_in_span']
                    for key, rec in dg['records'].items() if key[0] != 'none')
             for m in det}
    n_rec = sum(1 for key in dg['records'] if key[0] != 'none')
    _claim(ctx, 'VMD-FK outperforms FK and EMD-FK (Sec. 5 conclusion)', 'yes (experiment)',
           'detected: ' + ', '.join(f'{m} {"yes" if det[m] else "no"}' for m in det)
           + f'; over the {n_rec} noisy records of the sweep, detections with the band inside '
           'the 25.6 kHz span: ' + ', '.join(f'{m} {n}' for m, n in sweep.items()),
           REPRODUCED if det['vmd-fk'] and not (det['fk'] and det['emd-fk'])
           and counts['vmd-fk'] > max(counts['fk'], counts['emd-fk'])
           else NOT_REPRODUCED,
           f'{where}. The diagnosis runs on the mesh residual (the tooth-periodic part '
           'removed, docs/accuracy.md); at this SNR the spalls\' own contribution lies far '
           'under the noise; see the sweep for the SNRs at which each method finds them.'
           + _high_snr_note(dg))


def _clean_band_note(dc: Any, sg: dict[str, Any]) -> str:
    """Where the noise-free record's band lies relative to the span and the stop band."""
    top = dc.band_center_hz + dc.band_width_hz / 2
    if top > sg['stop_edge_hz']:
        return ('Noise-free, the band lies above the '
                f'{sg["stop_edge_hz"]:.0f} Hz stop-band edge of the anti-alias filter, where '
                f'the H0 record keeps {sg["stop_rms"]["H0"]:.3f} m/s² RMS against '
                f'{sg["stop_rms"]["healthy"]:.3f} healthy: unfiltered residue of the spall '
                '(model library), not a band a real analyser would offer')
    return (f'Noise-free, the band ({top:.0f} Hz upper edge) lies inside the 25.6 kHz span '
            '(the kurtogram offers no band above it, `fk_max_frequency_hz`), on the mesh '
            'residual of the record')


def _high_snr_note(dg: dict[str, Any]) -> str:
    rec = dg['records'].get(('white', '30 dB'))
    if rec is None:
        return ''
    a = rec['fk']
    d = a['d']
    imp = a['imp']
    if d.fault_detected or not a['found'] or imp.kind != 'none' or not imp.noise_sd > 0:
        return ''
    r = np.asarray(imp.residual)
    lo, hi = float(r.min() / imp.noise_sd), float(r.max() / imp.noise_sd)
    if not -lo > hi:
        return ''
    t_lo = float(np.argmin(r)) / r.shape[0] * imp.period_s
    return (f' At 30 dB, FK picks {d.band_center_hz:.0f} / {d.band_width_hz:.0f} Hz and finds '
            f'{len(a["found"])} pinion harmonics there, yet no impulse: the synchronous average '
            f'of the envelope has its largest excursion as a dip of {lo:.0f} sigma at '
            f'{t_lo * 1e3:.2f} ms into the revolution (largest peak {hi:.1f} sigma). In our '
            'signal the spall lowers the following mesh-entry peak (Section 2) instead of '
            'adding one, and the impulse test looks for peaks only')


def _db(ratio: float) -> str:
    return f'{20 * math.log10(max(ratio, 1e-300)):.0f} dB'


def _imp_text(imp: Any) -> str:
    if imp.kind == 'double':
        return f'double, {imp.impulse_interval_s * 1e3:.2f} ms apart (H = {imp.h_estimate})'
    return imp.kind


def _period_verdict(per: float) -> Verdict:
    return (REPRODUCED if abs(per - PAPER['impulse_period_s'])
            <= TOL['period_rel'] * PAPER['impulse_period_s'] else NOT_REPRODUCED)


def _claim(ctx: Context, claim: str, paper: str, ours: str, verdict: Verdict, why: str) -> None:
    ctx.claims.append({'claim': claim, 'paper': paper, 'ours': ours, 'verdict': verdict,
                       'why': why})


def _fmt_ratio(r: float) -> str:
    return 'far above (healthy = 0)' if r > 1e6 else f'{r:.0f}x'


def _worst(*verdicts: Verdict) -> Verdict:
    rank = [REPRODUCED, PARTLY, NOT_REPRODUCED]
    return max(verdicts, key=rank.index)


# --------------------------------------------------------------------------------------------
# Page
# --------------------------------------------------------------------------------------------

_GIVEN = {'rpm', 'duration_s', 'fs_hz', 'input_torque_nm', 'load_torque_nm', 'module_m',
          'pressure_angle_deg', 'face_width_m', 'youngs_modulus_pa', 'poisson_ratio', 'teeth',
          'mass_kg', 'inertia_kgm2', 'stiffness_n_per_m', 'damping_ns_per_m', 'radius_m',
          'depth_m', 'count', 'spalled_teeth'}
_WHY = {
    'mesh_damping_ratio': 'c_m = 2 ζ √(k_m m_e); the paper only cites [48]',
    'te_amplitude_m': "Δf'_ic of Eq. 13: a realistic ground-pair deviation, far below the "
                      'Eq. 14 tolerance bound (which would separate the teeth)',
    'te_phase_rad': 'φ of Eq. 13 (symbol only)',
    'bore_radius_m': "h_f = r_f / r_int in Sainsot's Eq. 5 (PHM-BGU default)",
    'width_model': 'the pits also shorten the load-carrying width (Chaari 2008); Eqs. 8-10 '
                   'alone lower k_m by ~2 % (docs/model.md)',
    'center_offset_m': 'pits centred on the pitch line ("near the pitch line")',
    'addendum_coeff': 'ISO 53 basic rack, no profile shift (not given)',
    'dedendum_coeff': 'ISO 53 basic rack, no profile shift (not given)',
    'line_of_action_angle_deg': 'y along the line of action: a_py is "in the direction of the '
                                'meshing line"',
    'noise_std_ms2': 'sensor noise (off); Section 4 of this page adds noise to the record',
    'seed': 'noise seed',
    'substeps': 'integration steps per output sample (converged, docs/model.md)',
    'settle_s': 'start transient discarded',
    'initial_angle_rad': 'tooth 0 enters contact at t = 0',
    'eccentricity_m': 'extension beyond the paper',
    'eccentricity_phase_rad': 'extension beyond the paper',
    'speed_fluctuation': 'extension beyond the paper',
    'transfer_path_hz': 'mesh-to-sensor resonance; off: a_py is the pinion body, as the '
                        "paper's simulation",
    'transfer_path_damping': 'used only with a transfer path',
    'te_harmonics_m': 'extension beyond the paper (off): Eq. 13 has the mesh fundamental only',
    'runout_modulation': 'extension beyond the paper (off)',
    'anti_alias': "the acquisition's anti-alias filter (B&K 3560C at 65,536 Hz: 25.6 kHz "
                  'span); the paper does not say whether its simulated signals were band-'
                  'limited',
    'anti_alias_hz': 'None = fs / 2.56 = 25.6 kHz, the usual analyser span',
}


def parameter_rows() -> list[tuple[str, str, str, str]]:
    """(field, value, source, why) for every model parameter, introspected from SimConfig."""
    from gear_sim_node.model import SimConfig

    cfg = SimConfig()
    rows: list[tuple[str, str, str, str]] = []

    def walk(obj: Any, prefix: str) -> None:
        for f in dataclasses.fields(obj):
            val = getattr(obj, f.name)
            name = f'{prefix}{f.name}'
            if dataclasses.is_dataclass(val):
                walk(val, f'{name}.')
                continue
            given = f.name in _GIVEN
            src = 'paper (Table 1 / Sec. 4)' if given else '**not given**: our choice'
            text = f'{val:g}' if isinstance(val, float) else repr(val)
            rows.append((name, text, src, '' if given else
                         _WHY.get(f.name, 'see docs/model.md')))

    walk(cfg, '')
    return rows


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    lines += ['| ' + ' | '.join(str(c).replace('|', '\\|') for c in r) + ' |' for r in rows]
    return '\n'.join(lines)


def _git_rev() -> str:
    try:
        rev = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], cwd=REPO, check=True,
                             capture_output=True, text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(['git', 'status', '--porcelain', '--untracked-files=no'],
                               cwd=REPO, check=True, capture_output=True, text=True,
                               timeout=10).stdout.strip()
        return rev + (' + uncommitted changes' if dirty else '')
    except (OSError, subprocess.SubprocessError):
        return 'unknown'


def write_page(ctx: Context, elapsed_s: float) -> Path:
    """Write docs/paper/README.md from the computed values and claims."""
    tv, sg, t2, dg = (ctx.values[k] for k in ('tvms', 'signals', 'table2', 'diag'))
    t_m = sg['t_m']
    counts: dict[str, int] = {}
    for c in ctx.claims:
        counts[c['verdict']] = counts.get(c['verdict'], 0) + 1
    headline = ', '.join(f'{counts.get(v, 0)} {v}' for v in
                         (REPRODUCED, PARTLY, NOT_REPRODUCED))
    mode = (f' (quick mode: {ctx.duration_s:g} s records, short SNR sweep)'
            if ctx.quick else '')
    s = tv['summary']
    p = []
    p.append('# Reproducing Shi et al., "Dynamic characteristics of a gear system with '
             'double-teeth spalling fault and its fault feature analysis"\n')
    p.append(f'Generated by `make paper` (`tools/make_paper.py`) in {elapsed_s:.0f} s{mode}, '
             f'code {_git_rev()}. Every number below is computed by that run from '
             '`gear_sim_node.model` and `gear_diag_node.dsp.pipeline`, except the paper\'s '
             'own values, which are quoted as such; every verdict is computed from our '
             'numbers by the rules stated in Section 5. Nothing was tuned to the paper.\n')
    p.append(f'**Claims: {headline}** (of {len(ctx.claims)}; table in Section 5).\n')
    p.append('Records: 65,536 Hz, '
             f'{ctx.duration_s:g} s, pinion {RPM:.0f} rpm (f_s = {sg["shaft_hz"]:g} Hz, '
             f'f_m = {sg["mesh_hz"]:g} Hz, t_m = {t_m * 1e3:g} ms) unless stated; spalled '
             'teeth 0 (single), 0+1 (H = 0), 0+2 (H = 1), 0+3 (H = 2); spall r = 0.75 mm, '
             'h = 1 mm, s = 3 (Sec. 4.1). All signals are the pinion acceleration a_py along '
             'the line of action in m/s², band-limited by the simulated acquisition\'s '
             f'anti-alias filter (-6 dB at {sg["span_hz"]:.0f} Hz = fs/2.56).\n')

    p.append('## Parameters the paper does not give, and what we chose\n')
    p.append('All fields of `SimConfig` at their defaults (the values used on this page), '
             'introspected at run time. Rationale in [../model.md](../model.md).\n')
    rows = parameter_rows()
    p.append(_table(('field', 'value', 'why'),
                    [(r[0], r[1], r[3]) for r in rows if 'not given' in r[2]]))
    p.append('\nFrom the paper (Table 1, Sec. 4): ' + ', '.join(
        f'{r[0]} = {r[1]}' for r in rows if 'not given' not in r[2]) + '.\n')
    p.append('Pipeline settings (`src/gear_diag_node/config/diag.yaml`): ' + ', '.join(
        f'{k} = {getattr(_diag_config("vmd-fk"), k)!r}' for k in (
            'vmd_K', 'vmd_alpha', 'vmd_tau', 'corr_threshold', 'emd_max_imf',
            'emd_fixed_sifts', 'fk_nlevel', 'fk_min_bandwidth_hz', 'min_line_snr',
            'harmonic_rel_tol', 'mesh_residual', 'fk_max_frequency_hz')) + ' (None = '
        'automatic: deepest level the window allows; narrowest band = f_m; highest band edge '
        '= fs/2.56). Not in the paper, our additions: the window\'s tooth-periodic part (mean '
        'and mesh harmonics) is subtracted before the decomposition (`mesh_residual`, the '
        'residual signal of gear diagnostics: on our model the stiffness step at every tooth '
        'engagement otherwise holds the kurtogram maximum, see docs/accuracy.md), and the '
        'kurtogram offers no band above the analysis span. K, alpha, tau and 0.6 are the '
        'paper\'s; not given by the '
        'paper: the EMD stopping rule, the FK depth, the band-pass shape, the '
        'envelope-spectrum window and what counts as a visible line. The paper also gives '
        'no noise model for its simulated signals, no spectrum normalisation or range for '
        'its sideband amplitudes and no unit for its RMS.\n')

    p.append('## 1. Mesh stiffness (Figs. 7-9, 13-14)\n')
    p.append(f'Healthy TVMS: mean {s.mean_n_per_m:.3e} N/m, single-contact zone '
             f'{s.single_zone_mean_n_per_m:.3e}, double-contact zone '
             f'{s.double_zone_mean_n_per_m:.3e} N/m, contact ratio {s.contact_ratio:.4f}. The '
             'paper prints no stiffness values.\n')
    rows = []
    for name in CASES:
        e = tv[name]
        rows.append((name, CASE_TITLE[name], str(len(e.get('times_s', ()))),
                     f'{e["max_drop_rel"] * 100:.1f} %',
                     f'{e["spacing_s"] * 1e3:.3f} ms = {e["spacing_s"] / t_m:.2f} t_m'
                     if 'spacing_s' in e else '-'))
    p.append(_table(('case', 'paper figure', 'dips per revolution', 'largest k_m reduction',
                     'dip spacing'), rows))
    p.append('\n![TVMS](tvms.png)\n')

    p.append('## 2. Simulated signals and spectra (Figs. 10-12, 15-16)\n')
    p.append('Spectra: single-sided amplitude spectrum of the noise-free a_py, rectangular '
             f'window over the whole record ({ctx.duration_s:g} s = '
             f'{ctx.duration_s * sg["shaft_hz"]:g} revolutions, so every pinion-order line '
             'falls on a bin), amplitude = 2|X_k|/N in m/s². "Sideband" = the line '
             f'n·f_m ± f_s, n = 1..{N_SB_MAX} '
             f'(0-{N_SB_MAX * sg["mesh_hz"] + sg["shaft_hz"]:.0f} Hz, our choice); the '
             'paper states neither its normalisation nor its range, so only ratios are '
             'compared. Impulse spacing: energy of the fault response (spalled minus healthy '
             'run, same start angle) averaged over pinion angle, two largest peaks at least '
             't_m/2 apart.\n')
    rows = []
    for name in ('single', 'H0', 'H1', 'H2'):
        e = sg[name]
        rows.append((name, f'{e["sideband_max"]:.4f} at {e["sideband_max_hz"]:.0f} Hz',
                     f'{PAPER["sideband_max"][name]:.3f}' if name in PAPER['sideband_max']
                     else '-', f'{e["off_grid_max"]:.4f}',
                     f'{e["spacing_s"] * 1e3:.3f} ms' if 'spacing_s' in e
                     else f'period {e["period_s"]:.4f} s',
                     f'{PAPER["impulse_spacing_s"][name] * 1e3:.1f} ms'
                     if name in PAPER['impulse_spacing_s'] else
                     f'period {PAPER["impulse_period_s"]} s',
                     f'{e["peak_lo"]:.2f}-{e["peak_hi"]:.2f}'))
    p.append(_table(('case', 'max sideband, ours (m/s²)', 'paper (no unit)',
                     f'largest line off the 25 Hz grid below {sg["f_disp_hz"]:.0f} Hz (m/s²)',
                     'impulse spacing, ours', 'paper',
                     'raw |a_py| peak per mesh period / median'), rows))
    a_sp, f_sp = sg['healthy_non_mesh_span']
    p.append(f'\nHealthy: 400 Hz line {sg["healthy_mesh_amp"]:.4f} m/s²; largest non-mesh line '
             f'{sg["healthy_non_mesh_max"]:.1e} m/s² (at {sg["healthy_non_mesh_hz"]:.0f} Hz) '
             f'up to {sg["f_disp_hz"]:.0f} Hz and {a_sp:.2f} m/s² (at {f_sp:.0f} Hz) up to '
             f'{sg["span_hz"]:.0f} Hz, where the largest mesh line is '
             f'{sg["healthy_mesh_max_span"]:.1f} m/s² at {sg["healthy_mesh_max_span_hz"]:.0f} '
             'Hz (the mesh harmonics near the model\'s modes, docs/model.md, dominate a_py). '
             'The largest non-mesh line is '
             f'{"on" if sg["healthy_line_on_beat_grid"] else "off"} a '
             f'{sg["beat_grid_hz"]:g} Hz grid: at {FS_HZ:g} Hz a mesh period is '
             f'{sg["samples_per_mesh"]:g} samples and the sampling pattern of the stiffness '
             f'jumps repeats every {sg["beat_samples"]} samples. The same healthy run at '
             f'{FS_CONTROL_HZ:g} Hz ({sg["control_samples_per_mesh"]:g} samples per mesh '
             f'period) has none: {sg["control_non_mesh_max"]:.1e} m/s² against a largest mesh '
             f'line of {sg["control_mesh_max"]:.2f} m/s² below {sg["f_disp_hz"]:.0f} Hz.\n')
    p.append('![sidebands](sidebands.png)\n')
    for name in CASES:
        p.append(f'![{name}](signal_{name}.png)\n')

    p.append('## 3. Table 2: effect of speed (H = 0)\n')
    rows = []
    for r in SPEEDS_RPM:
        o = t2['rows'][r]
        nz = t2['noisy'][r]
        q = PAPER['table2'][r]
        rows.append((f'{r:.0f}', f'{q[0]:g}', f'{q[1]:g}', f'{o[0]:.1f}', f'{nz[0]:.1f}',
                     f'{q[2]:g}', f'{q[3]:g}', f'{o[1]:.3f}', f'{nz[1]:.3f}',
                     f'{q[4]:g}', f'{q[5]:g}', f'{o[2]:.3f}', f'{nz[2]:.3f}'))
    p.append(_table(('rpm', 'RMS SIM', 'RMS EXPM', 'RMS ours', 'RMS ours+noise',
                     'kurt. SIM', 'kurt. EXPM', 'kurt. ours', 'kurt. ours+noise',
                     'S_a SIM', 'S_a EXPM', 'S_a ours', 'S_a ours+noise'), rows))
    p.append('\nSIM and EXPM: the paper\'s Table 2 (RMS unit not stated). Ours: Eqs. 15-17 '
             '(`gear_sim_node.model.rms/kurtosis/sa_parameter`) on the whole noise-free '
             f'{ctx.duration_s:g} s record, RMS in m/s². Ours+noise: the same records plus '
             'white Gaussian noise of '
             f'one standard deviation, {t2["noise_std"]:.1f} m/s², at all three speeds; its '
             f'level (SNR {t2["snr_kurt_db"]:.2f} dB at 1500 rpm) is the one that turns our '
             f'kurtosis into the EXPM kurtosis at 1500 rpm (independent Gaussian noise: '
             'u = sqrt((K_s - 3)/(K_t - 3)) - 1). That one number is fitted; everything else '
             'in the ours+noise columns is a prediction. The figure compares RMS normalised '
             'to 1500 rpm, since our RMS is ~100x the paper\'s.\n')
    p.append('![Table 2](table2.png)\n')
    p.append('![speeds](speeds.png)\n')

    p.append('## 4. Feature extraction: VMD-FK, FK, EMD-FK (Figs. 19-24)\n')
    snr_k, snr_r = dg['snr_kurt_db'], dg['snr_rms_db']
    main = dg['main']
    p.append(f'The paper diagnoses its measured record; we diagnose the simulated H = 0 '
             f'record ({RPM:.0f} rpm, {ctx.diag_duration_s:g} s, speed given as from a '
             'tachometer) noise-free and with noise. Main record: white Gaussian noise '
             f'(seed {SEED}) of std {dg["noise_std"]:.1f} m/s², SNR {snr_k:.2f} dB (measured '
             f'{main["measured_snr_db"]:.2f} dB): the level at which the record\'s kurtosis '
             f'({main["kurtosis"]:.3f}) is the paper\'s measured {PAPER["table2"][RPM][3]:g} '
             '(Table 2, EXPM, 1500 rpm), added after the anti-alias filter like a DAQ\'s own '
             'noise floor (the model\'s `SensorNoise` stage). The paper\'s Table 2 implies '
             f'a second estimate: {snr_r:.1f} dB if EXPM RMS² = SIM RMS² + noise² '
             f'({PAPER["table2"][RPM][1]}² = {PAPER["table2"][RPM][0]}² + noise²); the two '
             'disagree, so their experimental record is not just their simulation plus '
             'Gaussian noise. "Band-limited" noise is the same draw passed through the '
             'anti-alias filter first (noise entering before the filter). No transfer path: '
             'the model has one (`ExtensionParams.transfer_path_hz`) but the paper gives no '
             'pedestal resonance, and taking it from their FK band would make the Fig. 21 '
             'comparison circular.\n')
    rows = []
    for key, rec in (((('none', 'noise-free')), dg['clean']), (MAIN, main)):
        for m in ('vmd-fk', 'fk', 'emd-fk'):
            a = rec[m]
            d = a['d']
            rows.append((_record_title(rec, key), m, 'yes' if d.fault_detected else 'no',
                         d.fault_kind, '-' if d.h_estimate is None else str(d.h_estimate),
                         f'{d.band_center_hz:.0f} / {d.band_width_hz:.0f}',
                         'yes' if a['band_in_span'] else '**no**', f'{d.band_kurtosis:.2f}',
                         str(list(a['found'])),
                         str(list(a['selected_1based'])) if m != 'fk' else '-',
                         f'{d.processing_time_s * 1e3:.0f} ms'))
    p.append(_table(('record', 'method', 'fault detected', 'kind', 'H',
                     'FK band centre / width (Hz)', f'band inside {sg["span_hz"]:.0f} Hz span',
                     'band SK', 'pinion harmonics visible (0-500 Hz)', 'IMFs summed',
                     'time'), rows))
    p.append('\n"Visible" = at least '
             f'{_diag_config("fk").min_line_snr:g}x the local median of the envelope '
             'spectrum (the pipeline\'s own line test, `families.match_families`). VMD IMFs '
             'numbered by centre frequency, EMD IMFs in extraction order. A band above the '
             'span lies in the anti-alias filter\'s transition and stop band, where a real '
             'analyser shows nothing; a detection there would not survive a real '
             'acquisition\'s noise floor. Above the stop-band edge '
             f'({sg["stop_edge_hz"]:.0f} Hz, < -90 dB) the noise-free H0 record keeps '
             f'{sg["stop_rms"]["H0"]:.3f} m/s² RMS, the healthy one '
             f'{sg["stop_rms"]["healthy"]:.3f} m/s²: the spall adds content the anti-alias '
             'filter does not band-limit (it treats the contact-change jumps of k_m; the pit '
             'edges, where Eq. 8 gives k_m an infinite slope, apparently are not). The '
             'diagnosis does not offer kurtogram bands above the span '
             '(`fk_max_frequency_hz`, default fs/2.56), so that residue cannot carry a '
             'detection.\n')
    p.append('![VMD modes](vmd_modes.png)\n')
    p.append('![IMF correlations](imf_correlations.png)\n')
    p.append('![kurtogram](kurtogram.png)\n')
    p.append('![VMD-FK](vmd_fk.png)\n')
    p.append('![envelope spectra](envelope_spectra.png)\n')
    p.append('### SNR sweep (same record, same noise draw, noise scaled)\n')
    rows = []
    for key, rec in dg['records'].items():
        for m in ('vmd-fk', 'fk', 'emd-fk'):
            a = rec[m]
            d = a['d']
            rows.append((key[0], key[1] if key[0] != 'none' else '-',
                         f'{rec["snr_db"]:.1f}', f'{rec["kurtosis"]:.2f}', m,
                         'yes' if d.fault_detected else 'no', d.fault_kind,
                         '-' if d.h_estimate is None else str(d.h_estimate),
                         f'{d.band_center_hz:.0f} / {d.band_width_hz:.0f}',
                         'yes' if a['band_in_span'] else '**no**', str(len(a['found']))))
    p.append(_table(('noise', 'level', 'SNR (dB)', 'kurtosis', 'method', 'detected', 'kind',
                     'H', 'band (Hz)', 'band in span', 'harmonics visible'), rows))

    p.append('\n## 5. Every quantitative claim\n')
    p.append('Verdict rules: spacings within '
             f'{TOL["spacing_frac_tm"]:g} t_m; periods within {TOL["period_rel"] * 100:g} %; '
             f'values within {TOL["value_rel_reproduced"] * 100:g} % = reproduced, within a '
             f'factor {1 + TOL["value_rel_partly"]:g} = partly; orders and trends must match '
             'exactly; FK band: overlapping with a width within a factor 2 = reproduced, '
             'within a factor 8 = partly. Other rules are stated in the row. The Section 5 '
             'claims are '
             'checked on the main noisy record (the paper\'s are on its measured one).\n')
    p.append(_table(('claim', 'paper', 'ours', 'verdict', 'where we differ, why'),
                    [(c['claim'], c['paper'], c['ours'], f'**{c["verdict"]}**', c['why'])
                     for c in ctx.claims]))
    p.append('')
    page = ctx.out / 'README.md'
    page.write_text('\n'.join(p) + '\n', encoding='utf-8')
    return page


# --------------------------------------------------------------------------------------------
# Main
# --------------------------------------------------------------------------------------------

def run(out: Path, *, quick: bool = False, progress: bool = True) -> Context:
    """Compute everything, write the figures and the page into ``out``."""
    from tqdm import tqdm

    t0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    show = progress and sys.stderr.isatty()
    duration = 0.2 if quick else 1.0  # whole revolutions at every speed (5, 10, 15 in 0.2 s)
    ctx = Context(quick=quick, progress=show, duration_s=duration, diag_duration_s=duration,
                  out=out)
    steps = [('TVMS', step_tvms), ('signals', step_signals), ('Table 2', step_table2),
             ('diagnosis (VMD/FK/EMD)', step_diagnosis), ('claims', build_claims),
             ('figures', lambda c: (fig_tvms(c), fig_signals(c), fig_sidebands(c),
                                    fig_table2(c), fig_diagnosis(c)))]
    bar = tqdm(total=len(steps), desc='make paper', file=sys.stderr, unit='step',
               disable=not show)
    with bar:
        for name, fn in steps:
            bar.set_postfix_str(name)
            fn(ctx)
            bar.update(1)
    write_page(ctx, time.perf_counter() - t0)
    return ctx


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--out', type=Path, default=DEFAULT_OUT, help='output directory')
    ap.add_argument('--quick', action='store_true',
                    help='0.2 s records, short SNR sweep (for the test)')
    ap.add_argument('--no-progress', action='store_true', help='no progress bar')
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    ctx = run(args.out, quick=args.quick, progress=not args.no_progress)
    counts: dict[str, int] = {}
    for c in ctx.claims:
        counts[c['verdict']] = counts.get(c['verdict'], 0) + 1
    print(f'wrote {args.out / "README.md"} and {len(ctx.figures)} figures in '
          f'{time.perf_counter() - t0:.1f} s; claims: {counts}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
