"""The acquisition anti-alias filter of the simulator (model/antialias.py).

The filtered samples are checked against brute force: the same model run at q times the
sample rate (so every stiffness jump is resolved q times finer), low-pass filtered by the same
kernel h and decimated. That reference still aliases, q times less than plain sampling at
f_s (its error falls as 1/q: 5.3, 2.7, 1.4, 0.87 % RMS for q = 2, 4, 8, 16 at 1500 rpm), so
the tolerances below are set by the reference, not by the filter. Plain sampling (filter off)
differs from it by 16 % RMS: the aliased spectrum of the jumps of a(t).

The envelope-spectrum test is what the filter is for: without it the jumps alias into lines
at the beat of the mesh period with the sample period (16 Hz and 64 Hz at 1500 rpm and
65,536 Hz), which a diagnosis reads as gear-fault lines.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from gear_sim_node.model import SimConfig, Simulator, simulate
from gear_sim_node.model.antialias import anti_alias_kernel

FS = 65536.0


def _rel_rms(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b**2)))


def _filtered_decimated(fine: np.ndarray, q: int, fs_hz: float = FS) -> np.ndarray:
    """h * a on the fine grid (taps h(m / q) / q, zero phase), every q-th sample."""
    kernel = anti_alias_kernel(fs_hz / 2.56, fs_hz)
    w = kernel.half_width
    taps = kernel.impulse(np.arange(-w * q, w * q + 1) / q)
    taps /= taps.sum()
    return np.convolve(fine, taps, mode='same')[::q]


def _pair(cfg: SimConfig, q: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(filter on, filter off, oversampled reference) for ``n`` samples, all integrating with
    the same step 1 / (q f_s): the output at f_s with q substeps equals the q-times-faster
    run at every q-th sample (same steps, same states)."""
    coarse = cfg.replace(substeps=q, duration_s=n / FS)
    on = simulate(coarse).a_py
    off = simulate(coarse.replace(anti_alias=False)).a_py
    fine = simulate(cfg.replace(fs_hz=q * FS, substeps=1, anti_alias=False,
                                duration_s=(n + 64) / FS)).a_py
    return on, off, _filtered_decimated(fine, q)[:n]


@pytest.mark.parametrize('teeth', [(), (0, 2)])
def test_filtered_samples_match_an_oversampled_filtered_and_decimated_run(teeth: tuple) -> None:
    n = int(0.05 * FS)
    inner = slice(64, n - 64)  # the reference's own filter needs 32 samples each side
    cfg = SimConfig(rpm=1500.0, spalled_teeth=teeth)
    on, off, ref = _pair(cfg, 4, n)
    assert _rel_rms(on[inner], ref[inner]) < 0.04  # measured 2.7 %
    assert _rel_rms(off[inner], ref[inner]) > 0.10  # measured 16 %: aliasing
    # The residual is the reference's: it halves with twice the oversampling.
    on8, _, ref8 = _pair(cfg, 8, n)
    assert _rel_rms(on8[inner], ref8[inner]) < 0.02  # measured 1.4 %


def _envelope_lines(a: np.ndarray, freqs: tuple[float, ...]) -> dict[float, float]:
    """Envelope-spectrum lines in % of the envelope mean: band 2-12 kHz, Hilbert envelope,
    the middle 2 s (Hann window, 0.5 Hz bins, largest of the 3 bins at each line)."""
    sos = scipy.signal.butter(4, [2000.0, 12000.0], btype='band', fs=FS, output='sos')
    env = np.abs(scipy.signal.hilbert(scipy.signal.sosfiltfilt(sos, a)))
    cut = int(0.25 * FS)
    env = env[cut:cut + int(2.0 * FS)]
    window = np.hanning(env.shape[0])
    spec = 2.0 * np.abs(np.fft.rfft((env - env.mean()) * window)) / window.sum()
    df = FS / env.shape[0]
    out = {}
    for f in freqs:
        i = int(round(f / df))
        out[f] = 100.0 * float(spec[i - 1:i + 2].max()) / float(env.mean())
    return out


def test_healthy_envelope_spectrum_has_no_aliasing_lines_at_16_and_64_hz() -> None:
    cfg = SimConfig(rpm=1500.0, duration_s=2.5)
    on = _envelope_lines(simulate(cfg).a_py, (16.0, 64.0))
    off = _envelope_lines(simulate(cfg.replace(anti_alias=False)).a_py, (16.0, 64.0))
    # Measured: 64 Hz 0.034 % with the filter, 1.68 % without; 16 Hz 0.000 % vs 0.33 %.
    assert on[64.0] < 0.1 < 1.0 < off[64.0]
    assert on[16.0] < 0.01 < 0.2 < off[16.0]


def test_double_spall_keeps_its_rotation_lines_with_the_filter() -> None:
    cfg = SimConfig(rpm=1500.0, spalled_teeth=(0, 2), duration_s=2.5)
    lines = _envelope_lines(simulate(cfg).a_py, (16.0, 25.0, 50.0, 64.0))
    # Measured 4.4 % at 25 Hz (f_r) and 3.4 % at 50 Hz (2 f_r); the aliasing lines stay out.
    assert lines[25.0] > 3.0
    assert lines[50.0] > 2.0
    assert lines[64.0] < 0.2 and lines[16.0] < 0.05


def test_run_time_update_keeps_the_filtered_output_continuous() -> None:
    # rpm ramp and a new spall set at run time, filter on: the output around the change
    # matches the oversampled, filtered and decimated run given the same change at the same
    # simulated instant (the filtered stream applies it `lookahead_samples` ahead of what it
    # has returned).
    q = 4
    n2 = 9000
    cfg = SimConfig(rpm=1500.0)
    sim = Simulator(cfg.replace(substeps=q))
    fine = Simulator(cfg.replace(fs_hz=q * FS, substeps=1, anti_alias=False))
    # Stop where a tooth enters contact 8-24 samples ahead: that k_m jump is already simulated
    # and its band-limiting correction spans the returned and the buffered samples.
    pitch = sim.mesh_stiffness.pitch_angle_rad
    per_sample = cfg.rpm * np.pi / 30.0 / FS
    parts = [sim.step(3000)]
    while not 8 < (-sim.pinion_angle_rad % pitch) / per_sample < 24:
        parts.append(sim.step(4))
    head = np.concatenate(parts)
    n1 = head.shape[0]
    ahead = sim.lookahead_samples
    assert ahead == anti_alias_kernel(FS / 2.56, FS).half_width
    fine_head = fine.step(q * (n1 + ahead))
    for s in (sim, fine):
        s.update(rpm=2000.0, spalled_teeth=(0, 2))
    tail = sim.step(n2)
    fine_tail = fine.step(q * (n2 - ahead + 64))
    out = np.concatenate([head, tail])
    ref = _filtered_decimated(np.concatenate([fine_head, fine_tail]), q)[:n1 + n2]
    assert sim.mesh_stiffness.spalled_teeth == (0, 2)
    around = slice(n1 - 500, n1 + 2000)
    assert _rel_rms(out[around], ref[around]) < 0.04
    scale = np.sqrt(np.mean(ref[64:-64] ** 2))
    # Around the change: 4.2 % of the RMS (the reference's aliasing: up to 6.7 % in 64-sample
    # windows elsewhere); 26 % if the corrections of the buffered samples were lost.
    assert np.sqrt(np.mean((out - ref)[n1 - 32:n1 + 32] ** 2)) / scale < 0.08
    assert _rel_rms(out[64:n1 + n2 - 64], ref[64:n1 + n2 - 64]) < 0.04
    # No step at the chunk boundary where the update was made.
    jumps = np.abs(np.diff(out[n1 - 200:n1 + 200]))
    typical = np.abs(np.diff(out[:n1])).max()
    assert jumps.max() < 1.2 * typical


@pytest.mark.parametrize(('rows', 'cols', 'taps'), [(3, 257, 65), (7, 1601, 1601), (1, 64, 3)])
def test_row_convolution_is_scipys_fftconvolve_bit_for_bit(rows, cols, taps):
    from gear_sim_node.model.antialias import _convolve_rows

    rng = np.random.default_rng(rows * cols + taps)
    x, k = rng.standard_normal((rows, cols)), rng.standard_normal(taps)
    assert np.array_equal(_convolve_rows(x, k),
                          scipy.signal.fftconvolve(x, k[None, :], axes=1))

