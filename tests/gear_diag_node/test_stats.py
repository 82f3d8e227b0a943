import numpy as np
import pytest

from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.stats import (
    crest_factor,
    kurtosis,
    rms,
    sa,
    signal_stats,
    time_synchronous_average,
)


def test_indicators_match_their_textbook_values():
    t = np.arange(100000) / 100000.0
    sine = 3.0 * np.sin(2 * np.pi * 50 * t) + 7.0  # the offset is removed (Eq. 15)
    assert rms(sine) == pytest.approx(3.0 / np.sqrt(2), rel=1e-6)
    assert kurtosis(sine) == pytest.approx(1.5, rel=1e-4)
    assert sa(sine) == pytest.approx(np.pi**2 / 6, rel=1e-4)
    assert crest_factor(sine) == pytest.approx(np.sqrt(2), rel=1e-4)
    g = np.random.default_rng(0).standard_normal(10**6)
    s = signal_stats(g)
    assert s.kurtosis == pytest.approx(3.0, abs=0.03)
    assert s.sa == pytest.approx(np.pi, abs=0.02)


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_signal_stats_is_the_four_indicators_computed_alone(seed):
    # signal_stats shares one centring between the four: the same numbers, to the last bit
    rng = np.random.default_rng(seed)
    x = rng.standard_normal(65536) ** 3 * 10.0 ** rng.uniform(-3, 3) + rng.uniform(-50, 50)
    s = signal_stats(x)
    assert (s.rms, s.kurtosis, s.sa, s.crest_factor) == (rms(x), kurtosis(x), sa(x),
                                                         crest_factor(x))


def test_impulses_raise_kurtosis_and_sa_more_than_rms():
    g = np.random.default_rng(1).standard_normal(65536)
    spiky = g.copy()
    spiky[::2621] += 20.0
    assert kurtosis(spiky) > 3 * kurtosis(g)
    assert sa(spiky) / sa(g) > 1.5
    assert rms(spiky) / rms(g) < 1.5


def test_tsa_keeps_the_synchronous_part_and_averages_noise_out():
    fs, f = 8192.0, 25.3  # non-integer samples per revolution
    t = np.arange(int(fs * 4)) / fs
    sync = np.sin(2 * np.pi * 3 * f * t)
    x = sync + np.random.default_rng(2).standard_normal(t.size)
    profile, n = time_synchronous_average(x, fs, f, n_points=256)
    assert n == 101
    expected = np.sin(2 * np.pi * 3 * np.arange(256) / 256)
    assert np.abs(profile - expected).max() < 0.45
    assert np.std(profile - expected) < 0.15  # ~1/sqrt(101)


def test_tsa_guard_drops_end_revolutions_but_keeps_the_phase():
    fs, f = 1000.0, 10.0
    t = np.arange(1000) / fs
    x = np.sin(2 * np.pi * f * t)
    a, n_a = time_synchronous_average(x, fs, f)
    b, n_b = time_synchronous_average(x, fs, f, guard_samples=150)
    assert n_b < n_a
    np.testing.assert_allclose(a, b, atol=1e-9)


def test_errors_name_the_argument():
    with pytest.raises(DiagnosisError, match='shaft_hz=0'):
        time_synchronous_average(np.zeros(100), 100.0, 0)
    with pytest.raises(DiagnosisError, match='no whole revolution'):
        time_synchronous_average(np.zeros(100), 100.0, 0.5)
    with pytest.raises(DiagnosisError, match='at least 2 samples'):
        rms(np.zeros(1))


@pytest.mark.parametrize('level', [0.0, 9.81, -3.0])
def test_a_constant_signal_has_zero_rms_and_undefined_shape_indicators(level):
    import math
    import warnings

    x = np.full(1000, level)
    with warnings.catch_warnings():
        warnings.simplefilter('error')  # 0/0 is decided, not computed
        s = signal_stats(x)
    assert s.rms == 0.0
    assert math.isnan(s.kurtosis) and math.isnan(s.sa) and math.isnan(s.crest_factor)
    assert math.isnan(kurtosis(x)) and math.isnan(sa(x)) and math.isnan(crest_factor(x))


def test_the_simulator_table_2_statistics_are_the_diagnosis_ones():
    from gear_diag_node.dsp import stats
    from gear_sim_node.model import kurtosis, rms, sa_parameter

    x = np.random.default_rng(3).standard_normal(4096) ** 3
    assert (rms(x), kurtosis(x), sa_parameter(x)) == (stats.rms(x), stats.kurtosis(x),
                                                      stats.sa(x))
    assert np.isnan(kurtosis(np.ones(10))) and np.isnan(sa_parameter(np.ones(10)))


@pytest.mark.parametrize('shape', [(7,), (8,), (1,), (2,), (5, 6), (6, 5), (4, 3, 9)])
def test_median_is_numpys_median_to_the_last_bit(shape):
    from gear_diag_node.dsp.stats import median

    x = np.random.default_rng(sum(shape)).standard_normal(shape) * 1e3
    for axis in range(-1, len(shape)):
        for keepdims in (False, True):
            np.testing.assert_array_equal(median(x, axis=axis, keepdims=keepdims),
                                          np.median(x, axis=axis, keepdims=keepdims))
