import numpy as np
import pytest

from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.selection import imf_correlations, select_imfs, select_vmd_imfs
from gear_diag_node.dsp.vmd import vmd


def modes_and_signal():
    t = np.arange(4096) / 4096.0
    a = 3.0 * np.sin(2 * np.pi * 40 * t)
    b = 0.5 * np.sin(2 * np.pi * 400 * t)
    c = 0.2 * np.random.default_rng(0).standard_normal(t.size)
    return np.stack([a, b, c]), a + b + c


def test_imfs_above_threshold_are_summed():
    modes, x = modes_and_signal()
    r = select_imfs(x, modes, threshold=0.6)
    assert r.selected == (0,)
    assert not r.fallback
    np.testing.assert_allclose(r.reconstructed, modes[0])
    assert r.correlations[0] > 0.9 and r.correlations[1] < 0.6
    r2 = select_imfs(x, modes, threshold=0.1)
    assert r2.selected == (0, 1)
    np.testing.assert_allclose(r2.reconstructed, modes[0] + modes[1])


def test_when_none_passes_the_best_is_used_and_the_result_says_so():
    modes, x = modes_and_signal()
    r = select_imfs(x, modes[1:], threshold=0.6)
    assert r.fallback
    assert r.selected == (0,)
    assert 'no IMF has correlation > 0.6' in r.note and 'IMF1' in r.note


def test_constant_mode_has_zero_correlation_and_shapes_must_match():
    modes, x = modes_and_signal()
    modes[2] = 1.0
    assert imf_correlations(x, modes)[2] == 0.0
    with pytest.raises(DiagnosisError, match='modes have 10 samples, the signal 4096'):
        imf_correlations(x, np.zeros((2, 10)))
    with pytest.raises(DiagnosisError, match='threshold=1.5'):
        select_imfs(x, modes, threshold=1.5)


@pytest.mark.parametrize('threshold', [0.6, 0.3, 0.99])
def test_selection_on_vmd_spectra_is_the_selection_on_its_modes(threshold):
    # The pipeline selects on the solver's spectra; it must choose as select_imfs on the
    # time-domain modes does (also the fallback at 0.99) and reconstruct the same signal.
    _, x = modes_and_signal()
    res = vmd(x, K=4, max_iter=80)
    fast, slow = select_vmd_imfs(res, threshold=threshold), select_imfs(x, res.modes,
                                                                        threshold=threshold)
    assert (fast.selected, fast.fallback, fast.note) == (slow.selected, slow.fallback,
                                                         slow.note)
    np.testing.assert_allclose(fast.correlations, slow.correlations, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.reconstructed, slow.reconstructed, rtol=0,
                               atol=1e-13 * np.abs(x).max())


def test_selection_on_spectra_needs_a_native_result():
    _, x = modes_and_signal()
    res = vmd(x[:512], K=2, backend='vmdpy')
    with pytest.raises(DiagnosisError, match='native VMD result'):
        select_vmd_imfs(res)
