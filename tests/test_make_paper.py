"""tools/paper (make paper): its measurements and claim checks on known inputs, a quick run."""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]


sys.path.insert(0, str(REPO / 'tools'))
from paper import measurements as mp  # noqa: E402
from paper.constants import NOT_REPRODUCED, PARTLY, REPRODUCED  # noqa: E402
from paper.page import parameter_rows  # noqa: E402
from paper.runner import run  # noqa: E402

FS = 8192.0


def test_implied_snr_follows_from_signal_plus_uncorrelated_noise():
    # 3-4-5: noise rms 4 on signal rms 3 -> 20 log10(3/4).
    assert mp.implied_snr_db(3.0, 5.0) == pytest.approx(20 * math.log10(0.75))
    # The paper's 1500 rpm row gives about -13 dB.
    assert mp.implied_snr_db(1.225, 5.573) == pytest.approx(-12.94, abs=0.01)
    with pytest.raises(ValueError, match='expm_rms=1.0 must exceed sim_rms=2.0'):
        mp.implied_snr_db(2.0, 1.0)
    with pytest.raises(ValueError, match='must be positive'):
        mp.implied_snr_db(0.0, 1.0)


def test_kurtosis_matched_snr_turns_the_signal_kurtosis_into_the_target():
    rng = np.random.default_rng(3)
    n = 400_000
    # An impulsive signal: sparse Laplace-like bursts, kurtosis well above 3.
    x = rng.standard_normal(n) * (rng.random(n) < 0.05) * 4.0 + 0.3 * rng.standard_normal(n)
    k_x = float(np.mean((x - x.mean()) ** 4) / np.var(x) ** 2)
    snr = mp.kurtosis_matched_snr_db(k_x, 3.189)
    noise = rng.standard_normal(n) * np.std(x) / 10 ** (snr / 20)
    y = x + noise
    k_y = float(np.mean((y - y.mean()) ** 4) / np.var(y) ** 2)
    assert k_y == pytest.approx(3.189, abs=0.02)
    # Closed form: u = sqrt((K_s - 3)/(K_t - 3)) - 1 = 1 for K_s = 7, K_t = 4.
    assert mp.kurtosis_matched_snr_db(7.0, 4.0) == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ValueError, match='must lie in'):
        mp.kurtosis_matched_snr_db(5.0, 2.9)
    with pytest.raises(ValueError, match='must lie in'):
        mp.kurtosis_matched_snr_db(5.0, 6.0)


def test_two_impulse_gain_matches_the_spectrum_of_two_shifted_impulse_trains():
    fs, z, f_s = 8192.0, 16, 16.0  # t_m = 1/256 s = 32 samples: shifts are whole samples
    n = int(fs)
    t_rev = int(fs / f_s)
    one = np.zeros(n)
    one[::t_rev] = 1.0
    f, a1 = mp.amplitude_spectrum(one, fs)
    for h in (0, 1, 2):
        two = one + np.roll(one, (h + 1) * t_rev // z)
        _, a2 = mp.amplitude_spectrum(two, fs)
        for nm in (1, 3):
            fr = nm * z * f_s + f_s
            ratio = mp.line_amplitude(f, a2, fr) / mp.line_amplitude(f, a1, fr)
            assert ratio == pytest.approx(mp.two_impulse_gain(h, z), rel=1e-9)
    assert mp.two_impulse_gain(0, 16) == pytest.approx(2 * math.cos(math.pi / 16))
    assert mp.two_impulse_gain(7, 16) == pytest.approx(0.0, abs=1e-12)


def test_mesh_period_peaks_bins_the_largest_value_per_tooth():
    angle = np.linspace(0, 2 * 2 * np.pi, 3200, endpoint=False)
    x = np.ones_like(angle)
    x[(np.mod(angle, 2 * np.pi) > 3 * 2 * np.pi / 16) & (np.mod(angle, 2 * np.pi)
                                                         < 3.5 * 2 * np.pi / 16)] = -5.0
    peaks = mp.mesh_period_peaks(x, angle, 16)
    assert peaks[3] == 5.0
    assert np.all(np.delete(peaks, 3) == 1.0)


def test_band_limit_removes_the_noise_above_the_anti_alias_stop_band_only():
    fs = 65536.0
    w = np.random.default_rng(0).standard_normal(2**16)
    y = mp.band_limit(w, fs / 2.56, fs)
    assert np.std(y) == pytest.approx(np.std(w))
    f, aw = mp.amplitude_spectrum(w, fs)
    _, ay = mp.amplitude_spectrum(y, fs)
    low, high = f < 20000.0, f > 29000.0
    assert np.sqrt(np.mean(ay[high] ** 2)) < 1e-3 * np.sqrt(np.mean(aw[high] ** 2))
    assert np.sqrt(np.mean(ay[low] ** 2)) > 0.9 * np.sqrt(np.mean(aw[low] ** 2))


def test_amplitude_spectrum_gives_a_sinusoid_its_amplitude_and_dc_its_mean():
    t = np.arange(8192) / FS
    x = 0.5 + 2.0 * np.sin(2 * np.pi * 400.0 * t) + 0.3 * np.cos(2 * np.pi * 425.0 * t)
    f, a = mp.amplitude_spectrum(x, FS)
    assert a[0] == pytest.approx(0.5)
    assert mp.line_amplitude(f, a, 400.0) == pytest.approx(2.0)
    assert mp.line_amplitude(f, a, 425.0) == pytest.approx(0.3)
    assert mp.line_amplitude(f, a, 1000.0) < 1e-12


def test_sidebands_of_an_amplitude_modulated_mesh_tone_are_found_at_plus_minus_shaft_rate():
    t = np.arange(8192) / FS
    x = (1 + 0.2 * np.cos(2 * np.pi * 25.0 * t)) * np.sin(2 * np.pi * 400.0 * t)
    f, a = mp.amplitude_spectrum(x, FS)
    lines = dict(mp.sideband_lines(f, a, 400.0, 25.0, n_mesh=2))
    assert lines[375.0] == pytest.approx(0.1)
    assert lines[425.0] == pytest.approx(0.1)
    assert lines[775.0] < 1e-12 and lines[825.0] < 1e-12
    amp, freq = mp.max_non_mesh_line(f, a, 400.0, 2000.0)
    assert amp == pytest.approx(0.1) and freq in (375.0, 425.0)
    assert mp.max_mesh_line(f, a, 400.0, 2000.0) == pytest.approx(1.0)


def test_two_peak_spacing_takes_the_shorter_way_round_the_revolution():
    prof = np.zeros(400)
    prof[10], prof[390] = 5.0, 4.0  # 20 bins apart across the wrap
    prof[200] = 3.0
    tp = mp.two_peak_spacing(prof, period_s=0.04, min_separation_s=0.0005)
    assert tp.first_s == pytest.approx(10 * 1e-4)
    assert tp.spacing_s == pytest.approx(20 * 1e-4)
    assert tp.second_over_first == pytest.approx(0.8)


def test_revolution_profile_folds_energy_onto_pinion_angle():
    angle = np.linspace(0, 4 * 2 * np.pi, 4000, endpoint=False)  # four revolutions
    x = np.where(np.isclose(np.mod(angle, 2 * np.pi), np.pi, atol=1e-2), 3.0, 0.0)
    prof = mp.revolution_profile(x, angle, 100)
    assert int(np.argmax(prof)) == 50
    assert prof.sum() > 0 and np.count_nonzero(prof) <= 2


def test_period_from_autocorrelation_finds_the_impulse_train_period_not_a_multiple():
    fs = 65536.0
    x = np.zeros(int(fs))
    period = 0.04  # 2621.44 samples: not on the sample grid
    for k in range(25):
        i = int(round(k * period * fs))
        x[i:i + 3] = 1.0
    assert mp.period_from_autocorr(x, fs, 0.01, smooth_s=0.0005) == pytest.approx(period,
                                                                                  rel=1e-3)
    with pytest.raises(ValueError, match='too short'):
        mp.period_from_autocorr(x[:100], fs, 0.01)


def test_trend_and_the_verdicts_follow_their_stated_rules():
    assert mp.trend([1, 2, 3]) == 'rises'
    assert mp.trend([3, 2, 1]) == 'falls'
    assert mp.trend([1, 3, 2]) == 'mixed'
    assert mp.verdict_trend([10.4, 6.5, 2.4], 'falls') == REPRODUCED
    assert mp.verdict_trend([10.4, 6.5, 7.4], 'falls') == NOT_REPRODUCED
    assert mp.verdict_value(1.2, 1.0) == REPRODUCED
    assert mp.verdict_value(1.8, 1.0) == PARTLY
    assert mp.verdict_value(0.55, 1.0) == PARTLY
    assert mp.verdict_value(3.0, 1.0) == NOT_REPRODUCED
    assert mp.verdict_value(-1.0, 1.0) == NOT_REPRODUCED
    assert mp.verdict_spacing(0.0051, 0.005, 0.0025) == REPRODUCED
    assert mp.verdict_spacing(0.0075, 0.005, 0.0025) == NOT_REPRODUCED
    assert mp.verdict_spacing(math.nan, 0.005, 0.0025) == NOT_REPRODUCED
    assert mp.verdict_order([0.05, 0.04, 0.03], [0.019, 0.015, 0.011]) == REPRODUCED
    assert mp.verdict_order([0.05, 0.06, 0.03], [0.019, 0.015, 0.011]) == NOT_REPRODUCED
    assert mp.verdict_order([0.05, 0.05, 0.03], [0.019, 0.015, 0.011]) == NOT_REPRODUCED
    paper = {'vmd-fk': 5, 'fk': 1, 'emd-fk': 2}
    assert mp.verdict_harmonic_counts(dict(paper), paper) == REPRODUCED
    assert mp.verdict_harmonic_counts({'vmd-fk': 4, 'fk': 0, 'emd-fk': 4}, paper) == PARTLY
    assert mp.verdict_harmonic_counts({'vmd-fk': 0, 'fk': 0, 'emd-fk': 0}, paper) == (
        NOT_REPRODUCED)
    assert mp.verdict_harmonic_counts({'vmd-fk': 1, 'fk': 3, 'emd-fk': 0}, paper) == (
        NOT_REPRODUCED)
    assert mp.verdict_imf_selection((2,), (2,)) == REPRODUCED
    assert mp.verdict_imf_selection((4,), (2,)) == PARTLY
    assert mp.verdict_imf_selection((), (2,)) == NOT_REPRODUCED
    assert mp.verdict_band(20992.0, 1024.0, 20992.0, 1024.0) == REPRODUCED
    assert mp.verdict_band(21000.0, 4096.0, 20992.0, 1024.0) == PARTLY
    assert mp.verdict_band(16384.0, 32768.0, 20992.0, 1024.0) == NOT_REPRODUCED
    assert mp.verdict_band(31403.0, 2731.0, 20992.0, 1024.0) == NOT_REPRODUCED


def test_visible_harmonics_uses_the_pipelines_line_test_up_to_the_range():
    from gear_diag_node.dsp.envelope import envelope_spectrum

    fs = 4096.0
    t = np.arange(int(4 * fs)) / fs
    env = 1.0 + sum(0.5 / k * np.cos(2 * np.pi * 25.0 * k * t) for k in (1, 2, 3))
    env += 0.001 * np.random.default_rng(0).standard_normal(t.size)
    spec = envelope_spectrum(env, fs)
    found, lines = mp.visible_harmonics(spec, 25.0, 400.0, 500.0, 4.0, 0.01)
    assert found == (1, 2, 3)
    assert lines == pytest.approx((25.0, 50.0, 75.0), abs=0.05)
    found, _ = mp.visible_harmonics(spec, 25.0, 400.0, 60.0, 4.0, 0.01)
    assert found == (1, 2)


def test_every_model_parameter_is_listed_with_its_source():
    rows = parameter_rows()
    names = {r[0] for r in rows}
    assert {'rpm', 'pair.mesh_damping_ratio', 'pair.te_amplitude_m',
            'pair.pinion.bore_radius_m', 'spall.width_model'} <= names
    src = {r[0]: r[2] for r in rows}
    assert src['pair.module_m'].startswith('paper')
    assert 'not given' in src['pair.mesh_damping_ratio']
    assert all(r[3] for r in rows if 'not given' in r[2])


def test_quick_run_writes_the_page_the_figures_and_a_verdict_for_every_claim(tmp_path):
    ctx = run(tmp_path, quick=True, progress=False)
    page = (tmp_path / 'README.md').read_text(encoding='utf-8')
    for png in re.findall(r'!\[[^\]]*\]\(([^)]+\.png)\)', page):
        assert (tmp_path / png).stat().st_size > 5000, png
    assert len(ctx.figures) >= 12
    verdicts = {REPRODUCED, PARTLY, NOT_REPRODUCED}
    assert len(ctx.claims) >= 20
    assert all(c.verdict in verdicts for c in ctx.claims)
    assert page.count('| **') >= len(ctx.claims)
    # Section 5's record at its own noise level, by synchronous averaging (the node's method).
    averaged = [c for c in ctx.claims if 'synchronous averaging' in c.claim]
    assert len(averaged) == 1 and len(ctx.integrated) == 1
    assert ctx.integrated[0].h_true == 0 and ctx.integrated[0].revolutions >= 100
    # The paper's own values are quoted beside ours.
    for quoted in ('10.376', '17.098', '15.912', '20992', '0.019', '126.24'):
        assert quoted in page
    for png in ctx.figures:
        assert (tmp_path / png).stat().st_size < 250_000, png
    # The noise of the main record gives the paper's measured kurtosis (Table 2, EXPM).
    assert ctx.diag.main.kurtosis == pytest.approx(3.189, abs=0.15)
    # Every verdict is the one its rule gives for the numbers on the page, e.g. the spacings.
    spacing_claims = [c for c in ctx.claims if '(H+1) t_m apart' in c.claim]
    assert len(spacing_claims) == 3
    for c, h in zip(spacing_claims, (0, 1, 2), strict=True):
        s = ctx.signals.cases[f'H{h}'].spacing_s
        assert c.verdict == mp.verdict_spacing(s, (h + 1) * 0.0025, 0.0025)
    # Kinematic claims hold for any sane model: (H + 1) t_m from the stiffness.
    tv = ctx.tvms
    for h in (0, 1, 2):
        assert tv.cases[f'H{h}'].spacing_s == pytest.approx((h + 1) * tv.t_m, rel=0.02)
