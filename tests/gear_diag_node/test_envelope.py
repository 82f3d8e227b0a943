import numpy as np
import pytest

from gear_diag_node.dsp.envelope import (
    band_edges,
    bandpass_analytic,
    envelope_spectrum,
)
from gear_diag_node.dsp.errors import DiagnosisError

FS = 16384.0


def test_envelope_of_an_am_tone_is_its_modulation():
    t = np.arange(16384) / FS
    am = 1.0 + 0.5 * np.cos(2 * np.pi * 25.0 * t)
    x = am * np.sin(2 * np.pi * 3000.0 * t) + np.sin(2 * np.pi * 400.0 * t)
    bp = bandpass_analytic(x, FS, 2500.0, 3500.0)
    inner = slice(500, -500)
    np.testing.assert_allclose(bp.envelope[inner], am[inner], atol=0.01)
    # the 400 Hz tone outside the band is gone
    assert np.abs(bp.filtered - am * np.sin(2 * np.pi * 3000.0 * t))[inner].max() < 0.01


def test_envelope_spectrum_line_height_is_the_modulation_amplitude():
    t = np.arange(16384) / FS
    env = 2.0 + 0.5 * np.cos(2 * np.pi * 25.0 * t)
    s = envelope_spectrum(env, FS)
    assert s.resolution_hz == pytest.approx(1.0)
    i = int(np.argmax(s.amplitude))
    assert s.freqs_hz[i] == pytest.approx(25.0)
    assert s.amplitude[i] == pytest.approx(0.5, rel=1e-3)


def test_band_starting_at_zero_keeps_low_frequencies():
    t = np.arange(8192) / FS
    x = np.sin(2 * np.pi * 100.0 * t)
    bp = bandpass_analytic(x, FS, 0.0, FS / 4)
    np.testing.assert_allclose(bp.envelope[200:-200], 1.0, atol=1e-3)


def test_invalid_bands_are_refused():
    with pytest.raises(DiagnosisError, match=r'band \[3000.0, 2000.0\] Hz is invalid'):
        bandpass_analytic(np.zeros(1024), FS, 3000.0, 2000.0)
    with pytest.raises(DiagnosisError, match='transition=2'):
        bandpass_analytic(np.zeros(1024), FS, 1000.0, 2000.0, transition=2)
    with pytest.raises(DiagnosisError, match='at least 8'):
        envelope_spectrum(np.zeros(4), FS)
    assert band_edges(100.0, 400.0, FS) == (0.0, 300.0)


@pytest.mark.parametrize(('lo', 'hi', 'transition'), [
    (0.0, 3000.0, 0.1), (5120.0, 7168.0, 0.1), (100.0, 32768.0, 0.5), (2000.0, 2100.0, 1.0)])
def test_band_gain_is_the_raised_cosine_on_every_bin(lo, hi, transition):
    # The gain is computed on the band's support only; it must equal the closed form
    # evaluated on every bin (0 outside [lo - w/2, hi + w/2]).
    from gear_diag_node.dsp.envelope import _raised_cosine_band

    f = np.arange(32769) * 1.0
    w = transition * (hi - lo)

    def edge(u):
        return 0.5 - 0.5 * np.cos(np.pi * np.clip(u + 0.5, 0.0, 1.0))

    full = edge((hi - f) / w) * (edge((f - lo) / w) if lo > 0 else 1.0)
    np.testing.assert_array_equal(_raised_cosine_band(f, lo, hi, w), full)
