"""Measurements on simulated signals and the verdict rules (pure functions, tested)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from paper.constants import NOT_REPRODUCED, PARTLY, REPRODUCED, TOL, Verdict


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
