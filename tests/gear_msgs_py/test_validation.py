"""gear_msgs_py.validation.real_signal: the one "1-D, real, long enough, finite" check."""

from __future__ import annotations

import numpy as np
import pytest

from gear_msgs_py.errors import FrameError
from gear_msgs_py.validation import real_signal


class MyError(ValueError):
    pass


@pytest.mark.parametrize(('samples', 'kwargs', 'match'), [
    (np.ones((4, 64)), {}, r'signal must be 1-D, got shape \(4, 64\)'),
    (np.ones(8, dtype=complex), {}, 'signal must be real, got dtype complex128'),
    (np.array(['a'] * 8), {}, 'signal must be real numbers, got dtype <U1'),
    (np.ones(8, dtype=bool), {}, 'signal must be real numbers, got dtype bool'),
    (np.ones(15), {'min_length': 16}, 'signal has 15 samples, need at least 16'),
    (np.ones(0), {'max_length': 10}, 'signal has 0 samples, expected 1 to 10'),
    (np.ones(11), {'max_length': 10}, 'signal has 11 samples, expected 1 to 10'),
    (np.r_[1.0, np.nan, np.inf], {'name': 'x'}, r'x\[1\] = nan is not finite \(2 non-finite'),
    (np.array([1.0, 1e300]), {'dtype': np.float32}, r'signal\[1\] = inf is not finite'),
])
def test_bad_signals_raise_the_callers_error_naming_the_problem(samples, kwargs, match):
    with pytest.raises(MyError, match=match):
        real_signal(samples, error=MyError, **kwargs)


def test_a_good_signal_comes_back_contiguous_in_the_requested_dtype():
    x = np.arange(10, dtype=np.int16)[::2]
    out = real_signal(x, dtype=np.float32)
    assert out.dtype == np.float32 and out.flags.c_contiguous
    np.testing.assert_array_equal(out, [0, 2, 4, 6, 8])
    assert real_signal([1, 2]).dtype == np.float64
    with pytest.raises(FrameError, match='1-D'):  # the default error class
        real_signal(np.float64(1.0))
