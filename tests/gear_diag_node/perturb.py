"""Perturbations that carry no fault information (issue 14): the verdict must not change.

* a window shifted by a fraction of a revolution,
* another noise seed (sensor noise added at a fixed level),
* a speed error of the configured rpm (tachometer or nominal speed off by up to 0.5 %),
* a structural resonance 3 dB stronger or weaker (a second-order peaking filter, RBJ audio-EQ
  cookbook form, at any centre frequency of the analysis span: a sensor or mount change),
* a broadband change of 2 % of the RMS (an independent broadband component added).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter


@dataclass(frozen=True)
class Perturbation:
    shift_rev: float  # window start, fraction of a revolution
    seed: int
    speed_error: float  # relative, applied to the configured rpm
    resonance_hz: float
    resonance_gain_db: float
    broadband_rel: float  # RMS of the added broadband component / RMS of the signal


def peaking(x: np.ndarray, fs_hz: float, f0_hz: float, gain_db: float, q: float = 4.0
            ) -> np.ndarray:
    """Second-order peaking filter: gain ``gain_db`` at ``f0_hz``, unity far from it."""
    a_lin = 10.0 ** (gain_db / 40.0)
    w0 = 2.0 * np.pi * f0_hz / fs_hz
    alpha = np.sin(w0) / (2.0 * q)
    b = np.array([1 + alpha * a_lin, -2 * np.cos(w0), 1 - alpha * a_lin])
    a = np.array([1 + alpha / a_lin, -2 * np.cos(w0), 1 - alpha / a_lin])
    return lfilter(b / a[0], a / a[0], x)


def perturbed_window(record: np.ndarray, fs_hz: float, shaft_hz: float, window_s: float,
                     p: Perturbation, *, noise_rel: float) -> np.ndarray:
    """Cut a window ``p.shift_rev`` revolutions in, then apply the other perturbations."""
    i0 = int(round(p.shift_rev / shaft_hz * fs_hz))
    n = int(round(window_s * fs_hz))
    x = np.asarray(record[i0:i0 + n], dtype=np.float64)
    if x.shape[0] != n:
        msg = f'record too short for a {window_s} s window at shift {p.shift_rev} rev'
        raise ValueError(msg)
    rng = np.random.default_rng(p.seed)
    rms = float(np.std(x))
    x = x + noise_rel * rms * rng.standard_normal(n)
    x = peaking(x, fs_hz, p.resonance_hz, p.resonance_gain_db)
    # Broadband: white noise band-limited to the analysis span (a random-phase spectrum).
    spec = np.fft.rfft(rng.standard_normal(n))
    spec[np.fft.rfftfreq(n, 1.0 / fs_hz) > fs_hz / 2.56] = 0.0
    broad = np.fft.irfft(spec, n)
    return x + p.broadband_rel * rms * broad / np.std(broad)
