import numpy as np
import pytest
from scipy.signal import lfilter

from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.prewhiten import cepstral_prewhiten, synchronous_residual

FS = 16384.0


def resonance(x, f_hz, r=0.99):
    """Two-pole resonator at f_hz (a structural mode)."""
    w = 2 * np.pi * f_hz / FS
    return lfilter([1.0], [1.0, -2 * r * np.cos(w), r * r], x)


def test_the_prewhitened_spectrum_is_flat_and_the_phase_is_kept():
    rng = np.random.default_rng(1)
    x = resonance(rng.standard_normal(8192), 2000.0)
    w = cepstral_prewhiten(x)
    mag = np.abs(np.fft.rfft(w))[1:-1]
    assert mag.std() / mag.mean() < 1e-9
    np.testing.assert_allclose(np.angle(np.fft.rfft(w))[1:-1], np.angle(np.fft.rfft(x))[1:-1],
                               atol=1e-9)
    assert np.sqrt(np.mean(w * w)) == pytest.approx(1.0)


@pytest.mark.parametrize('gain_db', [-3.0, 3.0, 10.0])
def test_prewhitening_does_not_see_the_gain_of_a_structural_resonance(gain_db):
    # Impulses (a fault) ringing two modes; a gain on the whole path changes nothing after
    # prewhitening, and a gain on one mode only changes the bins where that mode dominates
    # by the ratio of the two modes' complex responses, not by the gain itself.
    rng = np.random.default_rng(2)
    src = np.zeros(8192)
    src[rng.choice(8192, 40, replace=False)] = 1.0
    src += 0.01 * rng.standard_normal(8192)
    a, b = resonance(src, 1500.0), resonance(src, 5000.0)
    g = 10 ** (gain_db / 20)
    wa = cepstral_prewhiten(a + b)
    np.testing.assert_allclose(wa, cepstral_prewhiten(g * (a + b)), atol=1e-9)
    wc = cepstral_prewhiten(g * a + b)
    # The impulses' timing survives: the strikes stay the largest samples.
    assert set(np.argsort(np.abs(wa))[-20:]) & set(np.argsort(np.abs(wc))[-20:])
    assert np.mean(wc ** 4) / np.var(wc) ** 2 > 3.0


def test_prewhitening_lets_weak_impulses_through_a_strong_tone():
    t = np.arange(16384) / FS
    rng = np.random.default_rng(3)
    # Jittered strikes (slip): not a line spectrum, so whitening keeps them.
    imp = np.zeros(t.size)
    imp[np.cumsum(rng.normal(512, 8, 31)).astype(int)] = 1.0
    x = (100 * np.sin(2 * np.pi * 400 * t) + resonance(imp, 3000.0)
         + 0.05 * rng.standard_normal(t.size))
    k_raw = np.mean((x - x.mean()) ** 4) / np.var(x) ** 2
    w = cepstral_prewhiten(x)
    k_white = np.mean(w ** 4) / np.var(w) ** 2
    assert k_raw < 2.0 and k_white > 5.0


def test_synchronous_residual_removes_every_shaft_harmonic_and_keeps_the_rest():
    t = np.arange(16384) / FS
    shaft = sum(np.cos(2 * np.pi * k * 25.0 * t + 0.3 * k) / k for k in range(1, 200))
    gear = sum(np.cos(2 * np.pi * k * (50.0 / 3.0) * t + k) for k in range(1, 20))
    other = 0.05 * np.cos(2 * np.pi * 81.13 * t) + 0.05 * np.cos(2 * np.pi * 118.9 * t)
    r = synchronous_residual(shaft + gear + other, FS, [25.0, 50.0 / 3.0])
    assert np.std(r - other) < 0.03 * np.std(other)


def test_prewhitening_refuses_bad_input_naming_it():
    with pytest.raises(DiagnosisError, match='must be 1-D with at least 16 samples'):
        cepstral_prewhiten(np.zeros((4, 4)))
    with pytest.raises(DiagnosisError, match='non-finite'):
        cepstral_prewhiten(np.r_[np.ones(20), np.nan])
    with pytest.raises(DiagnosisError, match='constant'):
        cepstral_prewhiten(np.ones(64))
    with pytest.raises(DiagnosisError, match=r'floor_rel=1.5 must be in \[0, 1\)'):
        cepstral_prewhiten(np.arange(64.0), floor_rel=1.5)
    with pytest.raises(DiagnosisError, match='must be numeric'):
        cepstral_prewhiten(np.array(['a'] * 20))


def test_synchronous_residual_refuses_bad_rates_naming_them():
    x = np.random.default_rng(0).standard_normal(4096)
    with pytest.raises(DiagnosisError, match='at least one shaft rate'):
        synchronous_residual(x, FS, [])
    with pytest.raises(DiagnosisError, match=r'shaft_hz=9000.0 must lie in \(0, fs/2'):
        synchronous_residual(x, FS, [9000.0])
    with pytest.raises(DiagnosisError, match='holds 0.5 mesh periods'):
        synchronous_residual(x, FS, [2.0])
