"""next_fast_len is scipy.fft.next_fast_len, for real and complex transforms."""

import pytest
import scipy.fft

from gear_msgs_py.fft_sizes import next_fast_len


@pytest.mark.parametrize('real', [True, False])
def test_the_lengths_are_scipys(real):
    for n in [*range(1, 5000), 65535, 65536, 65537, 131071, 262147, 1_000_003]:
        assert next_fast_len(n, real) == scipy.fft.next_fast_len(n, real), (n, real)


def test_a_length_below_one_is_refused():
    with pytest.raises(ValueError, match='target=0'):
        next_fast_len(0)
