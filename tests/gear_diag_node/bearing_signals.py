"""Synthetic rolling-element bearing fault signals for the tests (Randall & Antoni 2011, Sec. 2).

A localised defect strikes at mean spacing ``1 / f_defect``; the spacing jitters by a random
slip of ``jitter`` (relative standard deviation, rolling elements slip) and the mean rate may be
offset by ``slip``. Each strike rings a structural resonance (a damped sinusoid). An inner-race
defect turns with the shaft through the load zone: its strikes are amplitude-modulated at the
shaft rate (a ball defect at the cage rate: ``modulation_hz``). Deterministic shaft harmonics
(the machine's own periodic vibration) and Gaussian noise are added.
"""

from __future__ import annotations

import numpy as np


def bearing_signal(
    *,
    fs_hz: float = 48828.0,
    duration_s: float = 1.0,
    shaft_hz: float = 25.0,
    order: float = 3.245,
    slip: float = -0.01,
    jitter: float = 0.01,
    resonance_hz: float = 3000.0,
    damping: float = 0.05,
    load_modulation: float = 0.0,
    impulse: float = 1.0,
    shaft_harmonics: float = 0.5,
    noise: float = 0.3,
    seed: int = 0,
    resonance_gain_db: float = 0.0,
    modulation_hz: float | None = None,
) -> np.ndarray:
    """Return a bearing-fault vibration (g) as described in the module docstring."""
    rng = np.random.default_rng(seed)
    n = int(round(duration_s * fs_hz))
    t = np.arange(n) / fs_hz
    x = np.zeros(n)
    f_def = order * shaft_hz * (1.0 + slip)
    period = 1.0 / f_def
    ring_n = int(8.0 / (2 * np.pi * damping * resonance_hz) * fs_hz)
    tr = np.arange(ring_n) / fs_hz
    wd = 2 * np.pi * resonance_hz
    ring = np.exp(-damping * wd * tr) * np.sin(wd * tr)
    ring2 = np.exp(-damping * 2.1 * wd * tr) * np.sin(2.1 * wd * tr)
    gain = 10.0 ** (resonance_gain_db / 20.0)
    t_k = rng.uniform(0, period)
    while t_k < duration_s:
        i = int(t_k * fs_hz)
        f_mod = shaft_hz if modulation_hz is None else modulation_hz
        a = impulse * (1.0 + load_modulation * np.cos(2 * np.pi * f_mod * t_k))
        seg = slice(i, min(n, i + ring_n))
        x[seg] += a * (gain * ring[: seg.stop - i] + 0.5 * ring2[: seg.stop - i])
        t_k += period * (1.0 + jitter * rng.standard_normal())
    for k in range(1, 6):
        x += shaft_harmonics / k * np.cos(2 * np.pi * k * shaft_hz * t + k)
    return x + noise * rng.standard_normal(n)
