"""Synthetic gear-like vibration for the diagnosis tests (not the simulator).

Mesh harmonics of ``f_m = z_p f_p`` amplitude-modulated at the pinion rate (eccentricity),
plus, for spalled teeth, decaying resonance impulses once per revolution per spalled tooth,
at ``(tooth + phase) t_m`` into each revolution, plus white noise.
"""

from __future__ import annotations

import numpy as np


def gear_signal(
    *,
    fs_hz: float = 65536.0,
    duration_s: float = 1.0,
    rpm: float = 1500.0,
    teeth_pinion: int = 16,
    spalled: tuple[int, ...] = (),
    impulse_amp: float = 3.0,
    resonance_hz: float = 5000.0,
    damping: float = 0.04,
    mesh_amp: float = 1.0,
    am_depth: float = 0.2,
    noise_std: float = 0.1,
    phase_teeth: float = 0.3,
    seed: int = 0,
    gear_fault_teeth: int | None = None,
    jitter_s: float = 0.0,
    tooth_variation: float = 0.0,
    teeth_gear: int = 24,
) -> np.ndarray:
    """One channel in m/s^2. ``spalled``: indices of spalled pinion teeth.

    ``gear_fault_teeth``: put the impulses on the gear instead (its tooth count), once per
    gear revolution. ``jitter_s``: standard deviation of a random shift of every impulse
    (contact-time jitter from one revolution to the next), s. ``tooth_variation``: relative
    standard deviation of a gain of the mesh vibration per tooth of both wheels (pinion and a
    ``teeth_gear`` wheel; every real wheel differs from tooth to tooth), linear between tooth
    centres, drawn from its own random stream (the other draws do not change with it).
    """
    rng = np.random.default_rng(seed)
    n = int(round(fs_hz * duration_s))
    t = np.arange(n) / fs_hz
    fp = rpm / 60.0
    fm = fp * teeth_pinion
    am = 1.0 + am_depth * np.cos(2 * np.pi * fp * t + 0.7)
    x = np.zeros(n)
    if tooth_variation:
        teeth_rng = np.random.default_rng([seed, 1])
        for teeth, turns in ((teeth_pinion, fp * t), (teeth_gear, fp * t * teeth_pinion
                                                      / teeth_gear)):
            g = 1.0 + tooth_variation * teeth_rng.standard_normal(teeth)
            am = am * np.interp((turns * teeth) % teeth, np.arange(teeth + 1),
                                np.append(g, g[0]))
    for k, a in enumerate((1.0, 0.5, 0.3, 0.15), start=1):
        x += mesh_amp * a * am * np.sin(2 * np.pi * k * fm * t + 0.3 * k)
    t_m = 1.0 / fm
    if gear_fault_teeth is not None:
        period = gear_fault_teeth * t_m
    else:
        period = teeth_pinion * t_m
    ir_len = int(fs_hz * min(0.02, 8.0 / (damping * 2 * np.pi * resonance_hz)))
    tt = np.arange(ir_len) / fs_hz
    ir = np.exp(-damping * 2 * np.pi * resonance_hz * tt) * np.sin(2 * np.pi * resonance_hz * tt)
    rev = 0
    while spalled and rev * period < duration_s:
        for tooth in spalled:
            t0 = rev * period + (tooth + phase_teeth) * t_m
            if jitter_s > 0:
                t0 += jitter_s * rng.standard_normal()
            i = int(round(t0 * fs_hz))
            if i >= n or i < 0:
                continue
            seg = min(ir_len, n - i)
            x[i : i + seg] += impulse_amp * rng.uniform(0.9, 1.1) * ir[:seg]
        rev += 1
    return x + noise_std * rng.standard_normal(n)
