"""Hidden effects for the model-gap study, written from the physical definitions.

This module is deliberately independent of ``gear_model_gap.effects`` (the code the workflow
fits): other parametrisations, other numerics, and physics the fitted effects simplify.

* structural mode: a base-excited single-degree-of-freedom oscillator in the time domain
  (state-space, first-order hold via ``scipy.signal.cont2discrete``), its relative response
  added to the direct path;
* noise: white, pink (Voss-McCartney style sum of held random steps) or red (first-order
  low-pass) Gaussian noise at a signal-to-noise ratio;
* eccentricity: an eccentric wheel both modulates the mesh force (amplitude) and shifts the
  mesh in time by e / r_b per radian (phase) (McFadden 1986);
* speed fluctuation: the record is read at the warped times (:func:`read_warped`: an
  FFT-upsampled (x8) record and a quintic spline through it), and the kinematic
  acceleration scales with the speed squared;
* model changes (transmission error, spall, bearings, mesh damping) are new simulations of
  ``gear_sim_node`` with changed ``SimConfig`` fields (the physics lives in the simulator);
* outside the library: a bearing outer-race defect (impulses at a non-integer order with 1 %
  slip jitter, each ringing a 9 kHz mode) and an electrical interference line at a
  non-synchronous frequency with its second harmonic.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.interpolate
import scipy.signal

from gear_sim_node.model import SimConfig, simulate

__all__ = ['bearing_defect', 'eccentric_wheel', 'interference_lines', 'measurement_noise',
           'read_warped', 'simulate_changed', 'speed_variation', 'structural_mode']


def structural_mode(x: np.ndarray, fs_hz: float, natural_hz: float, damping: float,
                    gain: float) -> np.ndarray:
    """Direct path plus a mode: y = x + gain * 2 zeta w q' where q'' + 2 zeta w q' + w^2 q = x.

    The velocity response times 2 zeta w has unit gain at resonance, so ``gain`` is the
    mode's peak amplification over the direct path.
    """
    w = 2.0 * math.pi * natural_hz
    a = np.array([[0.0, 1.0], [-w * w, -2.0 * damping * w]])
    b = np.array([[0.0], [1.0]])
    c = np.array([[0.0, 2.0 * damping * w]])
    d = np.array([[0.0]])
    # First-order hold (the record is band-limited): no frequency warping, unlike the
    # bilinear transform without prewarping.
    ad, bd, cd, dd, _ = scipy.signal.cont2discrete((a, b, c, d), 1.0 / fs_hz, method='foh')
    num, den = scipy.signal.ss2tf(ad, bd, cd, dd)
    return x + gain * scipy.signal.lfilter(num[0], den, x)


def measurement_noise(x: np.ndarray, rng: np.random.Generator, snr_db: float,
                      colour: str) -> np.ndarray:
    """Add Gaussian noise of ``colour`` ('white', 'pink', 'red') at ``snr_db`` (power ratio)."""
    n = x.size
    if colour == 'white':
        e = rng.standard_normal(n)
    elif colour == 'pink':
        # Sum of random steps held for 2^k samples: about -3 dB per octave.
        e = np.zeros(n)
        for k in range(12):
            hold = 2 ** k
            steps = rng.standard_normal(n // hold + 1)
            e += np.repeat(steps, hold)[:n]
    elif colour == 'red':
        e = scipy.signal.lfilter([1.0], [1.0, -0.995], rng.standard_normal(n))
    else:
        raise ValueError(f'colour={colour!r} is not white, pink or red')
    e -= e.mean()
    e *= math.sqrt(np.mean(x * x) / np.mean(e * e) / 10.0 ** (snr_db / 10.0))
    return x + e


#: Upsampling of :func:`read_warped` (FFT), then a spline of degree :data:`WARP_SPLINE_DEGREE`.
WARP_UPSAMPLING = 8
WARP_SPLINE_DEGREE = 5


def read_warped(x: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """``x`` read at fractional sample ``positions`` (clipped to the record): time warping.

    Through the FFT-upsampled (x8) record and a quintic spline. A linear interpolation there
    errs by (omega h)^2 / 8 of the content at omega, -40 dB at 24 kHz: on a noise-free record
    that is broadband content no eccentric wheel or speed change makes, and it filled the
    bands between the mesh lines (0.1 % of the RMS, 16 dB above what the wheel puts in the
    510-697 Hz band at 1500 rpm; a noise floor was then fitted to it). The quintic spline's
    is -109 dB there (a 24 kHz sine read 0.37 sample late: 3.7e-6 of its amplitude).
    """
    up = WARP_UPSAMPLING
    xu = scipy.signal.resample(x, x.size * up)
    spline = scipy.interpolate.make_interp_spline(np.arange(xu.size), xu, k=WARP_SPLINE_DEGREE)
    return spline(np.clip(np.asarray(positions, dtype=np.float64) * up, 0, xu.size - 1))


def eccentric_wheel(x: np.ndarray, fs_hz: float, shaft_hz: float, mesh_hz: float,
                    depth: float, phase_rad: float, pm_index: float = 0.0) -> np.ndarray:
    """Force modulation (1 + depth cos) and a mesh-timing modulation of ``pm_index`` rad."""
    t = np.arange(x.size) / fs_hz
    arg = 2.0 * math.pi * shaft_hz * t + phase_rad
    if pm_index:
        x = read_warped(x, (t + pm_index * np.sin(arg) / (2.0 * math.pi * mesh_hz)) * fs_hz)
    return x * (1.0 + depth * np.cos(arg))


def speed_variation(x: np.ndarray, fs_hz: float, freq_hz: float, depth: float,
                    phase_rad: float) -> np.ndarray:
    """Speed omega_0 (1 + depth cos(2 pi f t + phase)): warped time, amplitude ~ speed^2."""
    t = np.arange(x.size) / fs_hz
    warp = t + depth / (2.0 * math.pi * freq_hz) * (
        np.sin(2.0 * math.pi * freq_hz * t + phase_rad) - math.sin(phase_rad))
    y = read_warped(x, warp * fs_hz)
    speed = 1.0 + depth * np.cos(2.0 * math.pi * freq_hz * t + phase_rad)
    return y * speed * speed


def simulate_changed(config: SimConfig, **changes: object) -> np.ndarray:
    """Simulate ``config`` with nested changes: keys ``pair.*``, ``extensions.*``, top level."""
    pair_changes = {k[5:]: v for k, v in changes.items() if k.startswith('pair.')}
    ext_changes = {k[11:]: v for k, v in changes.items() if k.startswith('extensions.')}
    bearing = changes.get('bearing_scale')
    top = {k: v for k, v in changes.items()
           if '.' not in k and k != 'bearing_scale'}
    pair = dataclasses.replace(config.pair, **pair_changes)
    if bearing is not None:
        def scale(g):
            k = g.bearing.stiffness_n_per_m * float(bearing)
            return dataclasses.replace(g, bearing=dataclasses.replace(
                g.bearing, stiffness_n_per_m=k))
        pair = dataclasses.replace(pair, pinion=scale(pair.pinion), gear=scale(pair.gear))
    ext = dataclasses.replace(config.extensions, **ext_changes)
    return simulate(config.replace(pair=pair, extensions=ext, **top)).a_py


def bearing_defect(x: np.ndarray, fs_hz: float, rng: np.random.Generator, shaft_hz: float,
                   order: float, level: float) -> np.ndarray:
    """Outer-race defect: impulses at ``order`` x shaft (1 % jitter) ringing a 9 kHz mode."""
    n = x.size
    period = fs_hz / (order * shaft_hz)
    times = []
    t = rng.uniform(0, period)
    while t < n:
        times.append(int(t))
        t += period * (1.0 + 0.01 * rng.standard_normal())
    imp = np.zeros(n)
    imp[times] = 1.0
    fr = min(9000.0, 0.35 * fs_hz)
    tt = np.arange(int(0.004 * fs_hz)) / fs_hz
    ring = np.exp(-2.0 * math.pi * fr * 0.05 * tt) * np.sin(2.0 * math.pi * fr * tt)
    y = scipy.signal.fftconvolve(imp, ring)[:n]
    return x + y * level * float(np.std(x)) / max(float(np.std(y)), 1e-300)


def interference_lines(x: np.ndarray, fs_hz: float, freq_hz: float, level: float
                       ) -> np.ndarray:
    """A non-synchronous line and its 2nd harmonic (half amplitude), RMS ``level`` x RMS(x)."""
    t = np.arange(x.size) / fs_hz
    y = np.sin(2.0 * math.pi * freq_hz * t + 0.3) + 0.5 * np.sin(4.0 * math.pi * freq_hz * t)
    return x + y * level * float(np.std(x)) / float(np.std(y))
