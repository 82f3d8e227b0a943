"""The diagnosis' FFTs give the same numbers through numpy and through scipy (both pocketfft).

gear_diag_node.dsp.fft uses numpy's in one-shot commands and scipy's once a long-running
process calls use_scipy(); a diagnosis must not depend on which.
"""

import numpy as np
import pytest
import scipy.fft

from gear_diag_node.dsp import fft


@pytest.mark.parametrize('n', [4096, 65536, 40000, 1001])
def test_numpys_and_scipys_transforms_are_the_same_bit_for_bit(n):
    rng = np.random.default_rng(n)
    x = rng.standard_normal(n)
    z = rng.standard_normal(n) + 1j * rng.standard_normal(n)
    n_fft = fft.next_fast_len(n, real=True)
    spec = np.fft.rfft(x, n_fft)
    assert np.array_equal(spec, scipy.fft.rfft(x, n_fft))
    assert np.array_equal(np.fft.irfft(spec, n_fft), scipy.fft.irfft(spec, n_fft))
    assert np.array_equal(np.fft.ifft(z), scipy.fft.ifft(z))
    rows = rng.standard_normal((3, n)) + 0j
    assert np.array_equal(np.fft.ifft(rows, axis=1), scipy.fft.ifft(rows.copy(), axis=1,
                                                                    overwrite_x=True))


def test_the_backend_is_numpys_until_scipy_is_asked_for(monkeypatch):
    monkeypatch.setattr(fft, '_backend', np.fft)
    assert fft.backend() == 'numpy'
    x = np.random.default_rng(0).standard_normal(8192)
    before = fft.rfft(x)
    fft.use_scipy()
    assert fft.backend() == 'scipy'
    assert np.array_equal(fft.rfft(x), before)
    assert np.array_equal(fft.ifft(before.copy(), overwrite_x=True), np.fft.ifft(before))
