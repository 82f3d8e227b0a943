import math

import numpy as np
import pytest

from gear_diag_node.dsp._kurtogram_kernels import _accumulate_moments, _kurtosis_from_moments
from gear_diag_node.dsp.errors import KurtogramError
from gear_diag_node.dsp.kurtogram import (
    _BLOCK,
    _filters,
    _firwin_lowpass,
    _Nodes,
    _split2,
    _split3,
    band_signal,
    complex_kurtosis,
    fast_kurtogram,
    max_level,
)

FS = 65536.0


def resonance_impulses(f_res, *, fs=FS, n=65536, rate_hz=25.0, damping=0.03, noise=0.05,
                       seed=1):
    rng = np.random.default_rng(seed)
    x = noise * rng.standard_normal(n)
    tt = np.arange(int(fs * 0.01)) / fs
    ir = np.exp(-damping * 2 * np.pi * f_res * tt) * np.sin(2 * np.pi * f_res * tt)
    for k in range(int(n / fs * rate_hz)):
        i = int(k * fs / rate_hz) + 50
        seg = min(ir.size, n - i)
        x[i:i + seg] += ir[:seg]
    return x


@pytest.mark.parametrize('f_res', [3000.0, 12000.0, 21000.0])
def test_best_band_contains_the_known_resonance(f_res):
    # Noise must drown the impulses' broadband onset away from the resonance, as in a real
    # machine; with almost no noise the shortest (widest, off-resonance) band wins instead.
    x = resonance_impulses(f_res, noise=0.2)
    x += 0.5 * np.sin(2 * np.pi * 400.0 * np.arange(x.size) / FS)
    r = fast_kurtogram(x, FS)
    assert r.center_hz - r.bandwidth_hz / 2 <= f_res <= r.center_hz + r.bandwidth_hz / 2
    assert r.kurtosis > 5.0
    assert r.z_score > 50.0
    assert r.bandwidth_hz <= 2048.0


def test_shape_levels_and_bandwidths_follow_the_1_3_binary_tree():
    r = fast_kurtogram(np.random.default_rng(0).standard_normal(8192), 8192.0)
    assert r.nlevel == 6 == max_level(8192)
    assert r.kurtogram.shape == (12, 3 * 2**6)
    expected = [0, 1, math.log2(3), 2, 1 + math.log2(3), 3]
    np.testing.assert_allclose(r.levels[:6], expected)
    # bandwidth fs * 2^-(k+1): level 1 -> fs/4, level log2(3) -> fs/6
    np.testing.assert_allclose(r.bandwidths_hz[:3], [4096.0, 2048.0, 8192.0 / 6])
    assert np.all(r.kurtogram >= 0.0)


def test_each_band_value_is_repeated_over_the_columns_it_covers():
    r = fast_kurtogram(resonance_impulses(5000.0, n=16384, fs=16384.0), 16384.0)
    row1 = r.kurtogram[1]  # level 1: two bands
    half = row1.size // 2
    assert np.all(row1[:half] == row1[0]) and np.all(row1[half:] == row1[half])


def test_band_signal_of_the_best_node_reproduces_its_kurtosis():
    x = resonance_impulses(9000.0)
    r = fast_kurtogram(x, FS)
    c = band_signal(x, r.best_level, r.best_band)
    assert np.iscomplexobj(c)
    assert complex_kurtosis(c) == pytest.approx(r.kurtosis, rel=1e-4)


def test_gaussian_noise_stays_below_the_detection_threshold():
    zs = [fast_kurtogram(np.random.default_rng(s).standard_normal(65536), FS).z_score
          for s in range(6)]
    assert max(zs) < 6.0


def test_complex_kurtosis_reference_values():
    rng = np.random.default_rng(3)
    g = (rng.standard_normal(200000) + 1j * rng.standard_normal(200000)) / np.sqrt(2)
    assert complex_kurtosis(g) == pytest.approx(0.0, abs=0.03)
    tone = np.exp(2j * np.pi * 0.1 * np.arange(4096))
    assert complex_kurtosis(tone) == pytest.approx(-1.0, abs=1e-4)  # mean of a partial cycle
    assert complex_kurtosis(rng.standard_normal(200000)) == pytest.approx(0.0, abs=0.05)
    assert complex_kurtosis(np.zeros(64, complex)) == 0.0


def test_min_bandwidth_restricts_the_winner_to_wide_bands():
    x = resonance_impulses(12000.0)
    r = fast_kurtogram(x, FS, min_bandwidth_hz=4000.0)
    assert r.bandwidth_hz >= 4000.0


def test_level_beyond_log2n_minus_7_is_refused():
    with pytest.raises(KurtogramError, match=r'nlevel=10 out of range.*1\.\.9'):
        fast_kurtogram(np.ones(65536) + np.arange(65536), FS, nlevel=10)
    with pytest.raises(KurtogramError, match='nlevel=1 out of range'):
        fast_kurtogram(np.random.default_rng(0).standard_normal(200), FS, nlevel=1)


def test_bad_signals_are_refused_naming_the_problem():
    with pytest.raises(KurtogramError, match='1-D'):
        fast_kurtogram(np.zeros((2, 4096)), FS)
    bad = np.zeros(4096)
    bad[7] = np.nan
    with pytest.raises(KurtogramError, match=r'signal\[7\] = nan is not finite'):
        fast_kurtogram(bad, FS)
    with pytest.raises(KurtogramError, match='fs_hz'):
        fast_kurtogram(np.zeros(4096), -1.0)
    with pytest.raises(KurtogramError, match='band=9 out of range'):
        band_signal(np.zeros(4096), 3, 9)


def test_candidates_start_at_the_maximum_and_keep_clear_of_each_other():
    x = resonance_impulses(12000.0, noise=0.2) + resonance_impulses(3000.0, noise=0.0,
                                                                    rate_hz=16.0)
    r = fast_kurtogram(x, FS, min_bandwidth_hz=400.0)
    c = r.candidates(3, min_bandwidth_hz=400.0)
    assert (c[0].center_hz, c[0].bandwidth_hz, c[0].kurtosis) == (
        r.center_hz, r.bandwidth_hz, r.kurtosis)
    assert c[0].z_score == pytest.approx(r.z_score)
    assert [b.kurtosis for b in c] == sorted((b.kurtosis for b in c), reverse=True)
    for i, a in enumerate(c):
        for b in c[:i]:
            overlap = (min(a.center_hz + a.bandwidth_hz / 2, b.center_hz + b.bandwidth_hz)
                       - max(a.center_hz - a.bandwidth_hz / 2, b.center_hz - b.bandwidth_hz))
            assert overlap <= 0.25 * a.bandwidth_hz
    # both resonances are among the candidates
    assert any(abs(b.center_hz - 3000.0) < b.bandwidth_hz for b in c)
    assert any(abs(b.center_hz - 12000.0) < b.bandwidth_hz for b in c)


def _reference_kurtogram(x, nlevel):
    """Antoni's 1/3-binary tree written directly with scipy.signal.lfilter in complex128.

    fir1(16, 0.4) modulated by exp(j pi n / 4) and its quadrature mirror, each output decimated
    by 2 keeping samples 1, 3, 5... (the upper branch times (-1)^n); the ternary bank fir1(24,
    0.267) modulated by exp(j 2 pi n / 12), shifted by 1/6 and 1/3, decimated by 3 keeping
    samples 2, 5, 8...; filter transients cut before the kurtosis.
    """
    from scipy.signal import firwin, lfilter

    n2, n3 = np.arange(17), np.arange(25)
    h = firwin(17, 0.4) * np.exp(1j * np.pi * n2 / 4)
    g = h[::-1] * (-1.0) ** n2
    h1 = firwin(25, 2.0 / 3.0 * 0.4) * np.exp(2j * np.pi * n3 / 12)
    bank3 = [h1, h1 * np.exp(2j * np.pi * n3 / 6), h1 * np.exp(2j * np.pi * n3 / 3)]
    x = x - x.mean()
    rows = {0.0: [complex_kurtosis(x)]}
    nodes = [x.astype(complex)]
    for k in range(1, nlevel + 1):
        if k < nlevel:
            thirds = [lfilter(b, 1, c)[2::3] for c in nodes for b in bank3]
            rows[k - 1 + math.log2(3)] = [complex_kurtosis(t[24:]) for t in thirds]
        children = []
        for c in nodes:
            a = lfilter(h, 1, c)[1::2]
            d = lfilter(g, 1, c)[1::2]
            d[1::2] *= -1.0
            children += [a, d]
        nodes = children
        rows[float(k)] = [complex_kurtosis(c[16:]) for c in nodes]
    return rows


def test_fast_tree_matches_a_direct_lfilter_implementation_of_antonis_tree():
    x = resonance_impulses(12000.0, n=16384, noise=0.2, seed=5)
    res = fast_kurtogram(x, FS)
    ref = _reference_kurtogram(x, res.nlevel)
    ncol = res.kurtogram.shape[1]
    assert sorted(ref) == pytest.approx(sorted(res.levels))
    for row, level in enumerate(res.levels):
        values = np.clip(np.array(ref[min(ref, key=lambda v: abs(v - level))], float), 0, None)
        got = res.kurtogram[row, :: ncol // values.size]
        # single-precision tree: kurtosis agrees to ~1e-5 of its scale
        np.testing.assert_allclose(got, values, rtol=1e-4, atol=1e-4 * max(values.max(), 1.0))
    center, level = res.center_hz, res.best_level
    b = res.best_band
    np.testing.assert_allclose(complex_kurtosis(band_signal(x, level, b)), res.kurtosis,
                               rtol=1e-4)
    assert 0 < center < FS / 2


@pytest.mark.parametrize(('numtaps', 'cutoff'), [(17, 0.4), (25, 2.0 / 3.0 * 0.4), (64, 0.1)])
def test_the_analysis_low_pass_is_matlab_fir1_as_scipy_firwin_computes_it(numtaps, cutoff):
    from scipy.signal import firwin

    h = _firwin_lowpass(numtaps, cutoff)
    np.testing.assert_allclose(h, firwin(numtaps, cutoff), rtol=0, atol=1e-15)
    assert h.sum() == pytest.approx(1.0, abs=1e-15)  # unit gain at DC


def test_the_banks_are_modulations_of_one_real_symmetric_prototype():
    # The identities the modulated polyphase bank rests on.
    h, g, h1, h2, h3 = _filters()
    w, w3 = _firwin_lowpass(17, 0.4), _firwin_lowpass(25, 2.0 / 3.0 * 0.4)
    k2, k3 = np.arange(17), np.arange(25)
    np.testing.assert_array_equal(w, w[::-1])
    np.testing.assert_allclose(h, w * np.exp(1j * np.pi * k2 / 4), rtol=0, atol=1e-14)
    np.testing.assert_allclose(g, h[::-1] * (-1.0) ** k2, rtol=0, atol=0)
    np.testing.assert_allclose(g, w * np.exp(3j * np.pi * k2 / 4), rtol=0, atol=1e-14)
    for f, c in enumerate([h1, h2, h3]):
        np.testing.assert_allclose(c, w3 * np.exp(2j * np.pi * (2 * f + 1) * k3 / 12), rtol=0,
                                   atol=1e-14)


def _lfilter_children(x, taps, step, flip_last):
    from scipy.signal import lfilter

    out = []
    for row in x:
        for f, c in enumerate(taps):
            y = lfilter(c, 1, row)[step - 1::step]
            if flip_last and f == len(taps) - 1:
                y[1::2] *= -1.0
            out.append(y)
    return np.array(out)


def _nodes(x):
    return _Nodes(np.ascontiguousarray(x.real, dtype=np.float32),
                  np.ascontiguousarray(x.imag, dtype=np.float32))


# Odd and even lengths, not divisible by 2 or 3, shorter than the filters, several blocks.
SPLIT_LENGTHS = [5, 17, 40, 999, 1000, 1001, 2 * 3 * _BLOCK + 7]


@pytest.mark.parametrize('n', SPLIT_LENGTHS)
@pytest.mark.parametrize('ternary', [False, True])
def test_each_split_is_lfilter_of_its_complex_filters_decimated(n, ternary):
    rng = np.random.default_rng(n)
    x = rng.standard_normal((3, n)) + 1j * rng.standard_normal((3, n))
    x[1] *= 100.0  # rows are independent of each other's scale
    h, g, h1, h2, h3 = _filters()
    if ternary:
        children, kurt = _split3(_nodes(x))
        ref = _lfilter_children(x.astype(np.complex64).astype(complex), [h1, h2, h3], 3, False)
    else:
        children, kurt = _split2(_nodes(x))
        ref = _lfilter_children(x.astype(np.complex64).astype(complex), [h, g], 2, True)
    got = children.complex()
    assert got.shape == ref.shape == (3 * (3 if ternary else 2), n // (3 if ternary else 2))
    # to single-precision rounding of each row's scale
    scale = np.abs(x).max(axis=1).repeat(3 if ternary else 2)[:, np.newaxis]
    assert np.all(np.abs(got - ref) <= 2e-6 * scale)
    if ref.shape[1] > 1:
        np.testing.assert_allclose(kurt, complex_kurtosis(ref), rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize('n', [1001, 4096])
@pytest.mark.parametrize('ternary', [False, True])
def test_splits_of_a_real_root_match_lfilter_and_skip_the_transient(n, ternary):
    x = resonance_impulses(7000.0, n=n, noise=0.3, seed=n)
    h, g, h1, h2, h3 = _filters()
    taps, step = ([h1, h2, h3], 3) if ternary else ([h, g], 2)
    start = len(taps[0]) - 1
    split = _split3 if ternary else _split2
    children, kurt = split(_Nodes.from_signal(x), start)
    ref = _lfilter_children(x[np.newaxis].astype(np.float32).astype(float), taps, step,
                            not ternary)
    np.testing.assert_allclose(children.complex(), ref, rtol=0, atol=2e-6 * np.abs(x).max())
    np.testing.assert_allclose(kurt, complex_kurtosis(ref[:, start:]), rtol=1e-5, atol=1e-5)


def test_the_ternary_split_can_return_only_the_kurtosis():
    x = resonance_impulses(7000.0, n=4096, noise=0.3)
    children, kurt = _split3(_Nodes.from_signal(x), 24, store=False)
    assert children is None
    np.testing.assert_array_equal(kurt, _split3(_Nodes.from_signal(x), 24)[1])


@pytest.mark.parametrize('offset', [0.0, 0.5, 3.0])
def test_band_kurtosis_from_raw_moments_is_centred(offset):
    # Raw moments about zero, centred at the end: right for a band with a large mean too.
    rng = np.random.default_rng(7)
    c = rng.standard_normal(5000) + 1j * rng.standard_normal(5000)
    c[::97] *= 8.0
    c += offset * (1 - 2j)
    re, im = c.real.astype(np.float32), c.imag.astype(np.float32)
    acc = np.zeros(8)
    for i0 in range(0, c.size, 700):  # in pieces, as block by block
        _accumulate_moments(re, im, i0, min(i0 + 700, c.size), acc)
    expected = complex_kurtosis(re + 1j * im.astype(float))
    assert _kurtosis_from_moments(acc, c.size) == pytest.approx(expected, rel=1e-5)
    assert complex_kurtosis(c - offset * (1 - 2j)) == pytest.approx(expected, rel=1e-5)


@pytest.mark.parametrize('scale', [1e30, 1e-30])
def test_the_kurtogram_does_not_depend_on_the_signal_scale(scale):
    # Single-precision band moments: fourth powers of 1e30 overflow, of 1e-30 underflow,
    # unless each run of samples is normalised first.
    x = resonance_impulses(12000.0, n=16384, noise=0.2, seed=5)
    ref = fast_kurtogram(x, FS)
    got = fast_kurtogram(x * scale, FS)
    assert np.isfinite(got.kurtogram).all()
    np.testing.assert_allclose(got.kurtogram, ref.kurtogram, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize(('fs', 'min_bw'), [(65536.0, 800.0), (65536.0, 2400.0),
                                            (65536.0, 16384.0), (50000.0, 1e-3),
                                            (65536.0, 5461.34), (20000.0, 20000.0)])
def test_a_tree_cut_at_the_narrowest_band_searched_finds_the_same_bands(fs, min_bw):
    # The rows down to a level do not depend on the levels below it: a search among bands at
    # least min_bw wide gets the same bands and kurtosis from the shallower tree.
    from gear_diag_node.dsp.kurtogram import level_for_bandwidth

    rng = np.random.default_rng(int(min_bw))
    x = rng.standard_normal(65536)
    x[::997] += 8.0 * rng.standard_normal(x[::997].size)
    full = fast_kurtogram(x, fs)
    depth = level_for_bandwidth(full.nlevel, fs, min_bw)
    assert 1 <= depth <= full.nlevel
    cut = fast_kurtogram(x, fs, nlevel=depth)
    for n in (1, 3, 8):
        assert (cut.candidates(n, min_bandwidth_hz=min_bw)
                == full.candidates(n, min_bandwidth_hz=min_bw)), (n, depth)
    # and it is the shallowest such tree: one level less loses a searched row
    if depth > 1:
        shallower = fast_kurtogram(x, fs, nlevel=depth - 1)
        eligible = shallower.bandwidths_hz[1:] >= min_bw * (1 - 1e-9)
        assert eligible.sum() < (full.bandwidths_hz[1:] >= min_bw * (1 - 1e-9)).sum()
