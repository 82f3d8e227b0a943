"""Tests of gear_diag_node.dsp.vmd: agreement with vmdpy 0.2, odd lengths, warm start, memory."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from gear_diag_node.dsp.errors import DiagnosisError, VMDError, VMDParameterError, VMDSignalError
from gear_diag_node.dsp.vmd import VMD_MIN_LENGTH, VMDResult, VMDWarmStart, vmd

pytest.importorskip('vmdpy')

N = 4096
_n = np.arange(N)


def _tones(n_samples: int = N, seed: int = 2) -> np.ndarray:
    rng = np.random.default_rng(seed)
    n = np.arange(n_samples)
    return (
        np.cos(2 * np.pi * 0.01 * n)
        + 0.5 * np.cos(2 * np.pi * 0.08 * n)
        + 0.3 * np.cos(2 * np.pi * 0.25 * n)
        + 0.1 * rng.standard_normal(n_samples)
    )


def _am_fm() -> np.ndarray:
    rng = np.random.default_rng(3)
    am = (1 + 0.5 * np.cos(2 * np.pi * 0.002 * _n)) * np.cos(2 * np.pi * 0.03 * _n)
    chirp = np.cos(2 * np.pi * (0.15 * _n + 0.5 * (0.05 / N) * _n**2))  # 0.15 -> 0.20
    return am + 0.7 * chirp + 0.05 * rng.standard_normal(N)


def _gear_like() -> np.ndarray:
    """Mesh tone and harmonic (400, 800 Hz) plus 25 Hz bursts ringing at 3 kHz, fs = 16384 Hz."""
    rng = np.random.default_rng(4)
    fs_hz = 16384.0
    t_s = _n / fs_hz
    x = np.cos(2 * np.pi * 400 * t_s) + 0.5 * np.cos(2 * np.pi * 800 * t_s)
    for t0 in np.arange(0.005, t_s[-1], 0.04):
        late = t_s >= t0
        dt = t_s[late] - t0
        x[late] += 2.0 * np.exp(-600.0 * dt) * np.sin(2 * np.pi * 3000 * dt)
    return x + 0.05 * rng.standard_normal(N)


def _corr(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.corrcoef(a, b)[0, 1])


def _assert_agree(ours: VMDResult, ref: VMDResult) -> None:
    assert ours.modes.shape == ref.modes.shape
    for k in range(ours.K):
        assert _corr(ours.modes[k], ref.modes[k]) >= 0.999, f'mode {k}'
    ref_f = ref.center_freqs
    # 0.1 % of the frequency; a DC-held mode is exactly 0 in both.
    np.testing.assert_allclose(ours.center_freqs, ref_f, rtol=1e-3, atol=1e-12)


AGREEMENT_CASES = {
    'tones_plus_noise': (_tones, {'K': 3}),
    'tones_init0': (_tones, {'K': 3, 'init': 0}),
    'am_and_fm_chirp': (_am_fm, {'K': 2}),
    'impulsive_gear_like': (_gear_like, {'K': 4}),
    'dc_mode_held': (lambda: _tones() + 2.0, {'K': 4, 'DC': True}),
    'tau_positive': (_tones, {'K': 3, 'tau': 1.0}),
    'random_init_seeded': (_tones, {'K': 3, 'init': 2, 'seed': 3}),
    'single_mode': (_tones, {'K': 1}),
}


@pytest.mark.parametrize('case', sorted(AGREEMENT_CASES))
def test_native_agrees_with_vmdpy_per_mode_and_centre_frequency(case: str) -> None:
    make, kwargs = AGREEMENT_CASES[case]
    x = make()
    ours = vmd(x, **kwargs)
    ref = vmd(x, backend='vmdpy', **kwargs)
    assert ours.backend == 'native'
    assert ref.backend == 'vmdpy'
    _assert_agree(ours, ref)
    # Same stopping sweep: vmdpy computes one sweep beyond the iterate it returns.
    assert ours.n_iter == ref.n_iter + 1 or (not ours.converged and not ref.converged)


def test_native_replicates_vmdpy_arithmetic_to_rounding_at_the_same_sweep() -> None:
    x = _gear_like()
    ref = vmd(x, K=4, backend='vmdpy')
    ours = vmd(x, K=4, max_iter=ref.n_iter)
    assert ours.n_iter == ref.n_iter
    scale = np.abs(ref.modes).max()
    assert np.abs(ours.modes - ref.modes).max() <= 1e-9 * scale
    np.testing.assert_allclose(ours.center_freqs, ref.center_freqs, rtol=1e-9)


def test_raw_vmdpy_call_drops_the_last_sample_of_an_odd_signal() -> None:
    from vmdpy import VMD

    x = _tones(1025)
    u, _, _ = VMD(x, 2000.0, 0.0, 3, False, 1, 1e-7)
    assert u.shape == (3, 1024)


@pytest.mark.parametrize('n_samples', [4095, 2049])
def test_odd_length_keeps_every_sample_and_agrees_with_padded_vmdpy(n_samples: int) -> None:
    x = _tones(n_samples)
    ours = vmd(x, K=3)
    ref = vmd(x, K=3, backend='vmdpy')
    assert ours.modes.shape == (3, n_samples)
    assert ref.modes.shape == (3, n_samples)
    _assert_agree(ours, ref)
    # The last sample is decomposed, not dropped: the modes rebuild it like any other sample.
    resid = x - ours.modes.sum(axis=0)
    assert abs(resid[-1]) < 5 * np.std(resid)
    assert _corr(ours.modes.sum(axis=0), x) > 0.99


def test_even_length_mirror_is_the_references_exactly() -> None:
    from gear_diag_node.dsp.vmd import _mirror

    x = np.arange(1.0, 17.0)
    mirrored, left = _mirror(x)
    ref = np.concatenate([x[:8][::-1], x, x[-8:][::-1]])
    assert left == 8
    np.testing.assert_array_equal(mirrored, ref)


def test_odd_length_mirror_has_length_two_n_and_is_a_smooth_periodic_extension() -> None:
    from gear_diag_node.dsp.vmd import _mirror

    x = np.arange(1.0, 18.0)  # 17 samples
    mirrored, left = _mirror(x)
    assert mirrored.size == 34
    assert left == 8
    np.testing.assert_array_equal(mirrored[left : left + 17], x)
    # Half-sample symmetric at both ends, and periodic wrap-around meets x[8], x[7].
    assert mirrored[left - 1] == x[0] and mirrored[left + 17] == x[-1]
    assert mirrored[-1] == x[8] and mirrored[0] == x[7]


def test_result_is_a_frozen_record_with_read_only_arrays() -> None:
    res = vmd(_tones(), K=3)
    assert res.modes.dtype == np.float64 and res.modes.shape == (3, N)
    assert res.center_freqs.shape == (3,)
    assert res.converged and res.u_diff <= 1e-7
    with pytest.raises(AttributeError):
        res.n_iter = 1  # type: ignore[misc]
    with pytest.raises(ValueError, match='read-only'):
        res.modes[0, 0] = 1.0


def test_centre_frequencies_recover_the_tones_in_cycles_per_sample() -> None:
    res = vmd(_tones(), K=3)
    np.testing.assert_allclose(np.sort(res.center_freqs), [0.01, 0.08, 0.25], rtol=2e-3)


def test_all_zero_signal_gives_zero_modes_and_finite_frequencies() -> None:
    res = vmd(np.zeros(256), K=3)
    assert np.all(res.modes == 0.0)
    assert np.all(np.isfinite(res.center_freqs))
    assert res.converged and res.n_iter == 1


def _sliding(hop: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(1)
    fs_hz = 65536.0
    t_s = np.arange(N + hop) / fs_hz
    x = (
        np.cos(2 * np.pi * 400 * t_s) * (1 + 0.4 * np.cos(2 * np.pi * 25 * t_s))
        + 0.6 * np.cos(2 * np.pi * 3000 * t_s + 0.3)
        + 0.4 * np.cos(2 * np.pi * 12000 * t_s)
        + 0.05 * rng.standard_normal(t_s.size)
    )
    return x[:N], x[hop : hop + N]


@pytest.mark.parametrize('hop', [256, 1024])
def test_warm_start_on_a_shifted_window_needs_fewer_sweeps_and_gives_the_same_modes(
    hop: int,
) -> None:
    first, second = _sliding(hop)
    previous = vmd(first, K=3)
    cold = vmd(second, K=3)
    ws = previous.warm_start(hop)
    assert ws.hop == hop and ws.modes is not None
    np.testing.assert_array_equal(ws.modes[:, : N - hop], previous.modes[:, hop:])
    np.testing.assert_array_equal(ws.modes[:, N - hop :], 0.0)
    warm = vmd(second, K=3, warm_start=ws)
    assert cold.converged and warm.converged
    assert warm.n_iter < cold.n_iter
    for k in range(3):
        assert _corr(warm.modes[k], cold.modes[k]) >= 0.999
    np.testing.assert_allclose(warm.center_freqs, cold.center_freqs, rtol=1e-3)


def test_warm_start_with_hop_beyond_the_window_keeps_only_centre_frequencies() -> None:
    first, second = _sliding(256)
    previous = vmd(first, K=3)
    ws = previous.warm_start(N)
    assert ws.modes is None
    np.testing.assert_array_equal(ws.center_freqs, previous.center_freqs)
    warm = vmd(second, K=3, warm_start=ws)
    assert warm.n_iter < vmd(second, K=3).n_iter


def test_warm_start_from_a_converged_result_on_the_same_window_stops_at_once() -> None:
    x = _tones()
    res = vmd(x, K=3)
    again = vmd(x, K=3, warm_start=res.warm_start())
    assert again.n_iter <= 3
    for k in range(3):
        assert _corr(again.modes[k], res.modes[k]) >= 0.9999


def _peak_bytes(x: np.ndarray, **kwargs: object) -> int:
    vmd(x[:64], K=2)  # compiled / loaded from cache outside the measurement
    tracemalloc.start()
    try:
        vmd(x, **kwargs)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return peak


def test_memory_is_order_k_n_and_does_not_grow_with_iterations() -> None:
    n, k = 16384, 7
    x = _tones(n)
    peak_few = _peak_bytes(x, K=k, max_iter=5)
    peak_many = _peak_bytes(x, K=k, max_iter=200, tol=1e-30)
    kn16 = k * n * 16  # one complex128 (K, N) array
    # real mode amplitudes (0.5), the float64 output (0.5), work vectors and one spectrum row:
    # 1.07 measured with the DCTs (1.43 with the mirrored FFT, 2.5 with complex modes)
    assert peak_many <= 1.6 * kn16
    # No per-iteration history: 195 more sweeps cost (almost) nothing. vmdpy would hold
    # 500 x 2N x K complex spectra, i.e. 1000 * kn16.
    assert peak_many - peak_few < 0.05 * kn16


def test_vmdpy_backend_rejects_what_it_cannot_do() -> None:
    x = _tones(256)
    with pytest.raises(VMDParameterError, match='max_iter=100 is not supported by the vmdpy'):
        vmd(x, K=2, max_iter=100, backend='vmdpy')
    res = vmd(x, K=2)
    with pytest.raises(VMDParameterError, match='warm_start is not supported by the vmdpy'):
        vmd(x, K=2, warm_start=res.warm_start(), backend='vmdpy')


def test_vmdpy_backend_with_seed_restores_the_global_random_state() -> None:
    np.random.seed(123)  # noqa: NPY002
    expected = np.random.rand()  # noqa: NPY002
    np.random.seed(123)  # noqa: NPY002
    vmd(_tones(256), K=2, init=2, seed=5, backend='vmdpy')
    assert np.random.rand() == expected  # noqa: NPY002


def test_seeded_random_init_is_reproducible() -> None:
    x = _tones(512)
    a = vmd(x, K=3, init=2, seed=11, max_iter=3)
    b = vmd(x, K=3, init=2, seed=11, max_iter=3)
    np.testing.assert_array_equal(a.modes, b.modes)


BAD_SIGNALS = [
    (np.ones((4, 64)), 'signal must be 1-D, got shape \\(4, 64\\)'),
    (np.ones(64, dtype=complex), 'signal must be real, got dtype complex128'),
    (np.array(['a'] * 64), 'signal must be real numbers, got dtype <U1'),
    (np.ones(VMD_MIN_LENGTH - 1), f'signal has {VMD_MIN_LENGTH - 1} samples, need at least 16'),
    (np.r_[np.ones(20), np.nan, np.ones(20)], r'signal\[20\] = nan is not finite \(1 non-fin'),
    (np.r_[np.ones(20), np.inf], r'signal\[20\] = inf is not finite'),
    (np.full(64, 1e160), r'signal power overflows float64 \(max \|x\| = 1e\+160 over 64 sa'),
]


@pytest.mark.parametrize('solver', ['admm', 'anderson'])
def test_finite_samples_whose_power_overflows_are_refused_by_both_solvers(solver):
    x = 1e160 * np.cos(0.1 * np.arange(512))
    with pytest.raises(VMDSignalError, match='signal power overflows float64'):
        vmd(x, K=2, solver=solver)
    # inside the range (1e140 m/s^2 here) it decomposes, with finite modes
    big = vmd(x * 1e-20, K=2, solver=solver)
    assert np.isfinite(big.modes).all() and np.isfinite(big.center_freqs).all()


@pytest.mark.parametrize(('signal', 'match'), BAD_SIGNALS)
def test_bad_signals_raise_a_signal_error_naming_the_problem(signal: object, match: str) -> None:
    with pytest.raises(VMDSignalError, match=match):
        vmd(signal)


BAD_PARAMETERS = [
    ({'alpha': 0.0}, 'alpha=0.0 must be finite and > 0'),
    ({'alpha': np.inf}, 'alpha=inf must be finite and > 0'),
    ({'alpha': 'big'}, "alpha='big' must be a real number"),
    ({'tau': -0.1}, 'tau=-0.1 must be finite and >= 0'),
    ({'tol': 0.0}, 'tol=0.0 must be finite and > 0'),
    ({'tol': np.nan}, 'tol=nan must be finite and > 0'),
    ({'K': 0}, 'K=0 must be an integer >= 1'),
    ({'K': 2.5}, 'K=2.5 must be an integer >= 1'),
    ({'K': True}, 'K=True must be an integer >= 1, not a bool'),
    ({'max_iter': 0}, 'max_iter=0 must be an integer >= 1'),
    ({'init': 3}, 'init=3 must be 0 \\(zero\\), 1 \\(uniform\\) or 2 \\(random\\)'),
    ({'init': True}, 'init=True must be 0'),
    ({'DC': 2}, 'DC=2 must be a bool'),
    ({'seed': -1}, 'seed=-1 must be an integer >= 0'),
    ({'backend': 'matlab'}, "backend='matlab' must be 'native' or 'vmdpy'"),
    ({'warm_start': {'center_freqs': [0.1]}}, 'warm_start must be a VMDWarmStart'),
]


@pytest.mark.parametrize(('kwargs', 'match'), BAD_PARAMETERS)
def test_bad_parameters_raise_a_parameter_error_naming_it_and_its_range(
    kwargs: dict[str, object], match: str
) -> None:
    with pytest.raises(VMDParameterError, match=match):
        vmd(np.ones(64), **kwargs)  # type: ignore[arg-type]


def test_numpy_integers_are_accepted_as_counts() -> None:
    res = vmd(_tones(256), K=np.int64(2), max_iter=np.int32(4), init=np.int8(1))
    assert res.K == 2 and res.n_iter <= 4


def test_warm_start_that_does_not_fit_raises_naming_the_expected_shape() -> None:
    x = _tones(256)
    res = vmd(x, K=2)
    with pytest.raises(VMDSignalError, match='center_freqs has shape \\(2,\\); expected \\(3,\\)'):
        vmd(x, K=3, warm_start=res.warm_start())
    with pytest.raises(VMDSignalError, match='modes has shape \\(2, 256\\); expected .* 200'):
        vmd(x[:200], K=2, warm_start=res.warm_start())
    bad = VMDWarmStart(center_freqs=[0.1, 0.7])
    with pytest.raises(VMDSignalError, match='must be finite and in \\[0, 0.5\\]'):
        vmd(x, K=2, warm_start=bad)
    with pytest.raises(VMDParameterError, match='hop=-1 must be >= 0'):
        res.warm_start(-1)


def test_errors_are_value_errors_for_callers_that_catch_builtins() -> None:
    assert issubclass(VMDSignalError, VMDError)
    assert issubclass(VMDParameterError, ValueError)
    with pytest.raises(ValueError, match='alpha'):
        vmd(np.ones(64), alpha=-1.0)


def test_relative_tolerance_is_scale_invariant_and_absolute_is_not():
    n = np.arange(4096)
    rng = np.random.default_rng(3)
    x = np.cos(2 * np.pi * 0.01 * n) + 0.5 * np.cos(2 * np.pi * 0.2 * n)
    x += 0.05 * rng.standard_normal(n.size)
    rel = [vmd(s * x, K=3, tol=1e-6, relative_tol=True) for s in (1.0, 100.0)]
    assert rel[0].converged and rel[1].converged
    assert rel[0].n_iter == rel[1].n_iter
    np.testing.assert_allclose(rel[1].modes, 100.0 * rel[0].modes, rtol=1e-9, atol=1e-9)
    # the relative test stops where u_diff first falls below tol * N * rms^2 (half-spectrum
    # energy of the mirrored signal)
    energy = np.sum(np.abs(np.fft.rfft(np.concatenate(
        [x[2047::-1], x, x[:2047:-1]]))[:4096]) ** 2) / 8192
    assert rel[0].u_diff <= 1e-6 * energy
    assert vmd(x, K=3, tol=1e-6 * energy, max_iter=rel[0].n_iter - 1).converged is False
    absolute = [vmd(s * x, K=3, tol=1e-6) for s in (1.0, 100.0)]
    assert absolute[1].n_iter > absolute[0].n_iter
    with pytest.raises(VMDParameterError, match='relative_tol'):
        vmd(x, relative_tol=1)


def test_fixed_point_modes_are_left_unchanged_by_the_mode_update():
    """The closed form u_k = f g_k / (1 + sum g) is the fixed point of the Gauss-Seidel sweep."""
    n = np.arange(4096)
    rng = np.random.default_rng(4)
    x = np.cos(2 * np.pi * 0.03 * n) + 0.7 * np.cos(2 * np.pi * 0.11 * n + 1.0)
    x += 0.3 * np.cos(2 * np.pi * 0.31 * n) + 0.05 * rng.standard_normal(n.size)
    ws = VMDWarmStart(center_freqs=np.array([0.029, 0.112, 0.30]))
    one = vmd(x, K=3, max_iter=1, warm_start=ws, init_modes='fixed_point')
    energy = np.sum(x**2) * 1.0  # ~ N rms^2: the scale of u_diff for a full change
    # only rounding moved: the first sweep found the modes where it would have put them
    assert one.n_iter == 1 and one.u_diff < 1e-14 * energy
    zero = vmd(x, K=3, max_iter=1, warm_start=ws)
    assert zero.u_diff > 1e-3 * energy
    # and the mode sum equals the Wiener share of the signal: sum_k g_k / (1 + sum g) < 1
    assert 0.9 < np.dot(one.modes.sum(axis=0), x) / np.dot(x, x) < 1.0


def test_tracking_from_the_previous_centre_frequencies_follows_the_converged_modes():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from gear_signals import gear_signal

    x = gear_signal(spalled=(3, 5), noise_std=0.3, seed=6, duration_s=1.25)
    win, hop = 65536, 16384
    a, b = x[:win], x[hop:hop + win]
    first = vmd(a, tol=1e-30, max_iter=500)
    converged = vmd(b, tol=1e-30, max_iter=500)

    def err(r):
        return np.linalg.norm(r.modes - converged.modes) / np.linalg.norm(converged.modes)

    tracked = vmd(b, tol=1e-30, max_iter=10, init_modes='fixed_point',
                  warm_start=VMDWarmStart(center_freqs=first.center_freqs))
    cold = vmd(b, tol=1e-30, max_iter=10)
    # 10 sweeps from the previous window's centre frequencies: 10x closer than cold (here
    # the noise modes' centres move by up to 260 Hz from one window to the next)
    assert err(tracked) < 0.02 and err(tracked) < 0.2 * err(cold)
    with pytest.raises(VMDParameterError, match='init_modes'):
        vmd(a, init_modes='ones')


@pytest.mark.parametrize('n_samples', [4096, 4095])
def test_mirrored_spectrum_is_the_mirror_phase_times_a_real_amplitude(n_samples: int) -> None:
    """The premise of the real-amplitude kernel: one known phase per bin, for even and odd N."""
    import scipy.fft

    from gear_diag_node.dsp.vmd import _amplitude, _mirror, _mirror_phase

    mirrored, left = _mirror(_tones(n_samples))
    spec = scipy.fft.rfft(mirrored)[:n_samples]
    phase = _mirror_phase(n_samples, left, 2 * n_samples)
    np.testing.assert_allclose(np.abs(phase), 1.0, rtol=1e-15)
    amp = _amplitude(spec, phase)
    assert np.abs(spec - amp * phase).max() <= 1e-14 * np.abs(spec).max()
    # a wrong phase (e.g. no rotation) leaves an imaginary part of the order of the spectrum
    assert np.abs(spec - spec.real).max() > 0.1 * np.abs(spec).max()


@pytest.mark.parametrize('k_modes', range(1, 10))
def test_fused_mode_updates_agree_with_the_per_mode_loop(k_modes: int) -> None:
    """Every fusion width (up to four modes per pass, and each remainder) against group = 1."""
    from gear_diag_node.dsp._vmd_kernels import admm_sweeps

    m_bins = 3000  # not a multiple of the block: a partial last block
    f = np.random.default_rng(k_modes).standard_normal(m_bins)

    def run(group: int, alpha: float) -> tuple[np.ndarray, np.ndarray, int]:
        u = np.zeros((k_modes, m_bins))
        omega = (0.5 / k_modes) * np.arange(k_modes)
        lam = np.zeros(m_bins)
        n_iter, _ = admm_sweeps(f, f.copy(), u, np.zeros(m_bins), lam, omega, alpha, 0.1,
                                False, -1.0, 30, 1.0 / (2 * m_bins), group)
        return u, omega, n_iter

    u1, om1, n1 = run(1, 2000.0)
    for group in (2, 3, 4):
        u, om, n = run(group, 2000.0)
        assert n == n1 == 30
        assert np.abs(u - u1).max() <= 1e-12 * np.abs(u1).max()
        np.testing.assert_allclose(om, om1, rtol=1e-12, atol=1e-15)
    # alpha so large that a product of four Wiener denominators would overflow: the sweep falls
    # back to the per-mode loop (bitwise), instead of inf / inf = NaN factors
    u_big, om_big, _ = run(4, 1e90)
    u_ref, om_ref, _ = run(1, 1e90)
    assert np.all(np.isfinite(u_big))
    np.testing.assert_array_equal(u_big, u_ref)
    np.testing.assert_array_equal(om_big, om_ref)


def test_vmd_errors_are_diagnosis_errors_and_value_errors():
    with pytest.raises(DiagnosisError, match='alpha'):
        vmd(np.ones(64) + np.arange(64), alpha=-1.0, tau=0.0, K=2)
    assert issubclass(VMDError, DiagnosisError) and issubclass(VMDError, ValueError)


def test_a_shifted_state_aligns_the_overlap_zeroes_the_new_samples_and_adds_up_hops():
    modes = np.arange(20.0).reshape(2, 10)
    state = VMDWarmStart(center_freqs=np.array([0.1, 0.2]), modes=modes)
    shifted = state.shifted(3)
    np.testing.assert_array_equal(shifted.modes[:, :7], modes[:, 3:])
    np.testing.assert_array_equal(shifted.modes[:, 7:], 0.0)
    np.testing.assert_array_equal(shifted.center_freqs, [0.1, 0.2])
    assert shifted.hop == 3 and shifted.shifted(2).hop == 5
    np.testing.assert_array_equal(shifted.shifted(2).modes, state.shifted(5).modes)
    assert state.shifted(10).modes is None and state.shifted(10).hop == 10
    with pytest.raises(VMDParameterError, match='hop=-1 must be >= 0'):
        state.shifted(-1)
    with pytest.raises(VMDParameterError, match=r"hop=1.5 must be an integer"):
        state.shifted(1.5)


def test_a_result_hands_over_the_same_state_as_shifting_its_unshifted_state():
    x = np.sin(2 * np.pi * 0.05 * _n) + 0.5 * np.sin(2 * np.pi * 0.2 * _n)
    res = vmd(x, K=2, max_iter=50)
    for hop in (0, 100, N - 1, N):
        a, b = res.warm_start(hop), res.warm_start(0).shifted(hop)
        assert (a.modes is None) == (b.modes is None) and a.hop == b.hop == hop
        if a.modes is not None:
            np.testing.assert_array_equal(a.modes, b.modes)


# --- solver='anderson': the fixed point of the sweeps, reached by accelerating the centres ---


def _fixed_point(x: np.ndarray, **kwargs: object) -> VMDResult:
    """The sweeps' own fixed point: ADMM run until u_diff is at rounding level."""
    res = vmd(x, tol=1e-28, max_iter=6000, **kwargs)
    assert res.u_diff < 1e-12 * np.dot(x, x)
    return res


def _rel_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


def _gear_burst_signal(n_samples: int, seed: int) -> np.ndarray:
    """Mesh harmonics with shaft AM, two resonance bursts per revolution, noise; fs 65,536 Hz."""
    rng = np.random.default_rng(seed)
    fs_hz = 65536.0
    t_s = np.arange(n_samples) / fs_hz
    x = (1.0 + 0.3 * np.cos(2 * np.pi * 25.0 * t_s)) * (
        np.cos(2 * np.pi * 400.0 * t_s) + 0.4 * np.cos(2 * np.pi * 800.0 * t_s + 0.5))
    for t0 in np.arange(0.003, t_s[-1], 0.04):
        for lag in (0.0, 0.0025):
            late = t_s >= t0 + lag
            dt = t_s[late] - t0 - lag
            x[late] += np.exp(-800.0 * dt) * (1.5 * np.sin(2 * np.pi * 3000.0 * dt)
                                             + np.sin(2 * np.pi * 21000.0 * dt))
    return x + 0.3 * rng.standard_normal(n_samples)


ANDERSON_CASES = {
    'tones_plus_noise': (_tones, {'K': 3}),
    'tones_init0': (_tones, {'K': 3, 'init': 0}),
    'am_and_fm_chirp': (_am_fm, {'K': 2}),
    'impulsive_gear_like': (_gear_like, {'K': 4}),
    'dc_mode_held': (lambda: _tones() + 2.0, {'K': 4, 'DC': True}),
    'random_init_seeded': (_tones, {'K': 3, 'init': 2, 'seed': 3}),
    'single_mode': (_tones, {'K': 1}),
    'gear_bursts_k7': (lambda: _gear_burst_signal(N, 1), {'K': 7}),
    'odd_length': (lambda: _tones(4095), {'K': 3}),
}


@pytest.mark.parametrize('case', sorted(ANDERSON_CASES))
def test_anderson_solver_lands_on_the_fixed_point_of_the_admm_sweeps(case: str) -> None:
    make, kwargs = ANDERSON_CASES[case]
    x = make()
    fast = vmd(x, solver='anderson', **kwargs)
    ref = _fixed_point(x, **kwargs)
    np.testing.assert_allclose(fast.center_freqs, ref.center_freqs, rtol=0, atol=1e-9)
    assert _rel_err(fast.modes, ref.modes) < 1e-7
    # the returned iterate passes the references' own stopping test, in far fewer sweeps
    assert fast.converged and fast.u_diff < 1e-12 * np.dot(x, x)
    assert fast.n_iter <= 11 < ref.n_iter or ref.n_iter <= 11


def test_anderson_solver_agrees_with_vmdpy_to_one_in_a_million_where_vmdpy_converges() -> None:
    x = _gear_burst_signal(16384, 12)  # vmdpy: about 10 s on a quiet core
    ref = vmd(x, K=7, backend='vmdpy')
    assert ref.converged  # the comparison is with vmdpy's answer, not with its sweep cap
    fast = vmd(x, K=7, solver='anderson')
    for k in range(7):
        assert _corr(fast.modes[k], ref.modes[k]) >= 0.999999, f'mode {k}'
    np.testing.assert_allclose(fast.center_freqs, ref.center_freqs, rtol=1e-3)


def test_anderson_solver_is_invariant_to_the_signal_gain_and_the_admm_stop_is_not() -> None:
    x = _gear_burst_signal(N, 2)
    a = vmd(x, K=7, solver='anderson')
    b = vmd(1000.0 * x, K=7, solver='anderson')
    np.testing.assert_allclose(b.center_freqs, a.center_freqs, rtol=0, atol=1e-10)
    assert _rel_err(b.modes, 1000.0 * a.modes) < 1e-8
    # the references' absolute test stops the louder signal at a different iterate
    c, d = vmd(x, K=7), vmd(1000.0 * x, K=7)
    assert c.n_iter != d.n_iter


def test_anderson_solver_follows_the_references_path_from_init_zero() -> None:
    """All centres start at 0: only the Gauss-Seidel sweeps break the symmetry."""
    x = _tones()
    res = vmd(x, K=3, init=0, solver='anderson')
    assert np.all(np.diff(np.sort(res.center_freqs)) > 0.01)


def test_fixed_point_map_is_a_descent_step_of_the_reduced_objective() -> None:
    import scipy.fft

    from gear_diag_node.dsp._vmd_kernels import fixed_point_map, fixed_point_modes

    x = _gear_burst_signal(N, 3)
    f = scipy.fft.dct(x, type=2)
    inv_t = 1.0 / (2 * N)
    freq = np.arange(N) * inv_t
    omega = np.array([0.004, 0.02, 0.05, 0.1, 0.2, 0.3, 0.4])
    alpha = 2000.0
    work = np.empty((2 * omega.size + 2, 1024))
    out = np.empty(omega.size)
    phi = fixed_point_map(f * f, freq, omega, alpha, False, out, work)
    # the closed-form modes, their centroids and the VMD functional, directly in numpy
    u = np.empty((omega.size, N))
    fixed_point_modes(f, omega, alpha, inv_t, u)
    np.testing.assert_allclose(out, (u**2 @ freq) / (u**2).sum(axis=1), rtol=1e-12)
    a = alpha * (freq[None, :] - omega[:, None]) ** 2
    functional = np.sum((f - u.sum(axis=0)) ** 2) + np.sum(a * u**2)
    assert phi == pytest.approx(functional, rel=1e-12)
    out2 = np.empty_like(out)
    assert fixed_point_map(f * f, freq, out, alpha, False, out2, work) < phi
    out_dc = np.empty_like(out)
    fixed_point_map(f * f, freq, np.r_[0.0, omega[1:]], alpha, True, out_dc, work)
    assert out_dc[0] == 0.0


def test_coarse_bins_keep_the_power_and_its_first_moment() -> None:
    from gear_diag_node.dsp.vmd import coarse_bins

    rng = np.random.default_rng(0)
    power = rng.random(1000) ** 4
    power[100:140] = 0.0  # empty groups take their mean frequency
    freq = np.arange(1000) / 2000.0
    pc, fc = coarse_bins(power, freq, 16)
    assert pc.size == 62 + 8  # 62 full groups and the 8 leftover bins as they are
    assert pc.sum() == pytest.approx(power.sum(), rel=1e-13)
    assert (pc * fc).sum() == pytest.approx((power * freq).sum(), rel=1e-13)
    assert np.all(np.diff(fc) > 0)


def test_signal_spectrum_is_the_dct_of_the_signal() -> None:
    """The native code takes the mirrored spectrum's real amplitude as a DCT-II of length N."""
    import scipy.fft

    from gear_diag_node.dsp.vmd import _amplitude, _mirror, _mirror_phase

    for n_samples in (4096, 4095):
        x = _tones(n_samples)
        mirrored, left = _mirror(x)
        amp = _amplitude(scipy.fft.rfft(mirrored)[:n_samples],
                         _mirror_phase(n_samples, left, 2 * n_samples))
        dct = scipy.fft.dct(x, type=2)
        assert np.abs(dct - amp).max() <= 1e-12 * np.abs(amp).max()


@pytest.mark.parametrize(('kwargs', 'match'), [
    ({'solver': 'newton'}, "solver='newton' must be 'admm' or 'anderson'"),
    ({'solver': 'anderson', 'tau': 0.5}, "solver='anderson' needs tau=0"),
    ({'solver': 'anderson', 'backend': 'vmdpy'}, 'solver are not supported by the vmdpy'),
])
def test_bad_solver_options_raise_naming_them(kwargs: dict, match: str) -> None:
    with pytest.raises(VMDParameterError, match=match):
        vmd(_tones(256), K=2, **kwargs)


def test_fixed_point_map_leaves_out_a_bin_shared_by_two_centres_instead_of_nan() -> None:
    from gear_diag_node.dsp._vmd_kernels import fixed_point_map

    power = np.ones(64)
    freq = np.arange(64) / 128.0
    out = np.empty(3)
    work = np.empty((8, 1024))
    # two centres exactly on bin 0, the third elsewhere
    phi = fixed_point_map(power, freq, np.array([0.0, 0.0, 0.3]), 2000.0, False, out, work)
    assert np.isfinite(phi) and np.all(np.isfinite(out))
    assert out[0] == out[1] > 0.0  # both pulled by the power above bin 0


@pytest.mark.parametrize('n_samples', [4096, 4097, 333])
def test_mode_spectra_give_the_time_domain_correlations_and_sums(n_samples) -> None:
    # ModeSpectra works on the solver's amplitudes (no inverse transform per mode): its
    # correlations and sums must be those of the synthesised modes, odd lengths included
    # (Nyquist quirk, mirror centre), and for a signal with an offset.
    from gear_diag_node.dsp.selection import imf_correlations

    x = _tones(n_samples) + 2.5
    res = vmd(x, K=4, max_iter=60)
    spectra = res.spectra
    assert spectra is not None and spectra.n_samples == n_samples
    np.testing.assert_allclose(spectra.correlations(), imf_correlations(x, res.modes),
                               rtol=0, atol=1e-12)
    scale = np.abs(res.modes).max()
    for rows in [(0,), (1, 3), (0, 1, 2, 3)]:
        summed = spectra.synthesise(rows, summed=True)
        np.testing.assert_allclose(summed, res.modes[list(rows)].sum(axis=0), rtol=0,
                                   atol=1e-14 * scale)
    np.testing.assert_array_equal(spectra.synthesise((2,))[0], res.modes[2])


def test_a_mode_without_variance_has_zero_correlation_from_the_spectra() -> None:
    from dataclasses import replace

    res = vmd(_tones(), K=3, max_iter=40)
    amplitudes = np.array(res.spectra.amplitudes)
    amplitudes[1] = 0.0
    nyquist = np.array(res.spectra.nyquist)
    nyquist[1] = 0.0
    silent = replace(res.spectra, amplitudes=amplitudes, nyquist=nyquist)
    r = silent.correlations()
    assert r[1] == 0.0 and r[0] != 0.0 and np.all(np.abs(r) <= 1.0)


def test_native_modes_are_synthesised_once_on_first_access() -> None:
    res = vmd(_tones(), K=3, max_iter=20)
    assert 'modes' not in vars(res)  # not computed by the solver
    first = res.modes
    assert res.modes is first and not first.flags.writeable
    with pytest.raises(VMDParameterError, match='exactly one of spectra'):
        VMDResult(center_freqs=res.center_freqs, n_iter=1, converged=True)
