import numpy as np
import pytest

from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.residual import mesh_harmonic_amplitudes, mesh_residual

FS = 65536.0


def _periodic(t: np.ndarray, mesh_hz: float, seed: int = 0) -> np.ndarray:
    """A tooth-periodic waveform with every harmonic up to Nyquist, 1/k spectrum."""
    rng = np.random.default_rng(seed)
    n_harm = int((FS / 2 - mesh_hz / 2) // mesh_hz)
    return sum(rng.normal() / k * np.cos(2 * np.pi * k * mesh_hz * t + rng.uniform(0, 2 * np.pi))
               for k in range(1, n_harm + 1))


def _impulses(n: int, period: int) -> np.ndarray:
    train = np.zeros(n)
    train[::period] = 1.0
    ring = np.exp(-np.arange(200) / 20.0) * np.sin(1.3 * np.arange(200))
    return np.convolve(train, ring, 'same')


@pytest.mark.parametrize('mesh_hz', [400.0, 437.3, 1210.7])
def test_the_tooth_periodic_part_is_removed_and_the_once_per_turn_impulses_kept(mesh_hz):
    n = 65536
    t = np.arange(n) / FS
    periodic = _periodic(t, mesh_hz)
    spall = 0.05 * _impulses(n, int(FS / (mesh_hz / 16)))  # once per pinion turn (16 teeth)
    r = mesh_residual(periodic + spall, FS, mesh_hz)
    kept = spall - spall.mean()
    # The once-per-turn train's own lines at multiples of 16 f_shaft ~ k f_m are part of
    # the tooth-periodic sum: at most 1/16 of its power goes, so corr >= sqrt(15/16) = 0.968.
    assert np.std(r - kept) < 0.26 * np.std(kept)
    assert np.corrcoef(r, kept)[0, 1] > 0.96
    # ... and the periodic part, 20x stronger than the train, is gone.
    assert np.std(r) < 1.01 * np.std(kept)
    assert np.std(periodic) > 20 * np.std(kept)


def test_sidebands_at_the_shaft_rate_are_left_alone():
    t = np.arange(65536) / FS
    mesh = np.cos(2 * np.pi * 400.0 * t) + 0.3 * np.cos(2 * np.pi * 800.0 * t + 0.4)
    sidebands = 0.02 * (np.cos(2 * np.pi * 375.0 * t) + np.cos(2 * np.pi * 825.0 * t + 1.0))
    r = mesh_residual(mesh + sidebands, FS, 400.0)
    assert np.std(r - sidebands) < 0.01 * np.std(sidebands)


def test_amplitudes_equal_the_direct_hann_weighted_projection():
    rng = np.random.default_rng(3)
    n, mesh_hz = 8192, 523.1
    x = rng.normal(size=n) + _periodic(np.arange(n) / FS, mesh_hz, seed=4)
    a = mesh_harmonic_amplitudes(x, FS, mesh_hz)
    w = np.hanning(n)
    y = x - x.mean()
    k = np.arange(1, a.shape[0] + 1)[:, None]
    direct = (w * y * np.exp(-2j * np.pi * k * mesh_hz * np.arange(n) / FS)).sum(axis=1) / w.sum()
    assert np.max(np.abs(a - direct)) < 1e-4 * np.max(np.abs(direct))


def test_a_healthy_simulated_gear_leaves_only_the_sensor_noise():
    from gear_sim_node.model import SimConfig, simulate

    noise = 15.0
    x = simulate(SimConfig(duration_s=1.0, noise_std_ms2=noise, seed=5)).a_py
    r = mesh_residual(x, FS, 400.0)
    assert np.std(x) > 10 * noise
    assert np.std(r) == pytest.approx(noise, rel=0.05)


@pytest.mark.parametrize(('n', 'fs', 'mesh', 'field'), [
    (65536, FS, 40000.0, 'mesh_hz'),
    (65536, FS, float('nan'), 'mesh_hz'),
    (65536, -1.0, 400.0, 'fs_hz'),
    (512, FS, 400.0, 'mesh periods'),
])
def test_bad_arguments_are_rejected_naming_the_problem(n, fs, mesh, field):
    with pytest.raises(DiagnosisError, match=field):
        mesh_residual(np.ones(n), fs, mesh)


def _reference_residual(x: np.ndarray, fs_hz: float, mesh_hz: float) -> np.ndarray:
    """The residual computed with numpy alone, every step a whole-window array."""
    from gear_diag_node.dsp.residual import PHASE_GRID

    y = x - x.mean()
    n = y.shape[0]
    n_harm = int(np.floor((fs_hz / 2 - mesh_hz / 2) / mesh_hz))
    u = np.mod(np.arange(n) * (mesh_hz / fs_hz), 1.0) * PHASE_GRID
    cell = np.minimum(np.floor(u).astype(np.int64), PHASE_GRID - 1)
    frac = u - cell
    w = np.hanning(n)
    wy = w * y
    grid = (np.bincount(cell, weights=wy * (1.0 - frac), minlength=PHASE_GRID)
            + np.roll(np.bincount(cell, weights=wy * frac, minlength=PHASE_GRID), 1))
    resp = np.sinc(np.arange(1, n_harm + 1) / PHASE_GRID) ** 2
    coeffs = np.fft.rfft(grid)[1:n_harm + 1] / (resp * w.sum())
    c = np.zeros(PHASE_GRID // 2 + 1, dtype=complex)
    c[1:n_harm + 1] = coeffs / resp * PHASE_GRID
    periodic = np.fft.irfft(c, PHASE_GRID)
    nxt = np.where(cell + 1 == PHASE_GRID, 0, cell + 1)
    return y - ((1.0 - frac) * periodic[cell] + frac * periodic[nxt])


def test_the_compiled_phase_grid_gives_bitwise_the_numpy_residual():
    # The compiled passes compute each sample's phase where they use it, in numpy's order.
    rng = np.random.default_rng(5)
    t = np.arange(65536) / FS
    for mesh_hz in (400.0, 437.3, 1234.567, 400.0 * (1 + 1e-9)):
        x = _periodic(t, mesh_hz, seed=int(rng.integers(100))) + rng.standard_normal(t.size)
        np.testing.assert_array_equal(mesh_residual(x, FS, mesh_hz),
                                      _reference_residual(x, FS, mesh_hz))
    # a strided, read-only float32 view is copied, not misread
    y = (rng.standard_normal(2 * 8192)).astype(np.float32)[::2]
    y.flags.writeable = False
    np.testing.assert_array_equal(mesh_residual(y, FS, 400.0),
                                  _reference_residual(y.astype(np.float64), FS, 400.0))
