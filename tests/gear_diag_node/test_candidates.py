import sys
from pathlib import Path

import numpy as np
import pytest

from gear_diag_node.dsp.bearing import bearing_orders, parse_bearing
from gear_diag_node.dsp.candidates import (
    line_threshold,
    modulation_hz,
    score_candidates,
    slip_log_amplitude,
)
from gear_diag_node.dsp.envelope import EnvelopeSpectrum, bandpass_analytic, envelope_spectrum
from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.families import DEFAULT_FAMILIES, FaultFamily, speeds_from_rpm
from gear_diag_node.dsp.prewhiten import cepstral_prewhiten

sys.path.insert(0, str(Path(__file__).parent))
from bearing_signals import bearing_signal  # noqa: E402

FS = 48828.0
ORDERS = bearing_orders(parse_bearing('n=8,d=0.235,D=1.245,angle=0'))
FAMILIES = DEFAULT_FAMILIES + ORDERS.families()
SPEEDS = speeds_from_rpm(1500.0)


def ses(x, fs=FS):
    w = cepstral_prewhiten(x)
    bp = bandpass_analytic(w, fs, 0.0, fs / 2.56)
    return envelope_spectrum(bp.envelope ** 2, fs)


def rank(x, families=FAMILIES, **kw):
    return score_candidates(ses(x), families, SPEEDS, max_freq_hz=2000.0, **kw)


@pytest.mark.parametrize('seed', [0, 1, 2])
@pytest.mark.parametrize('slip', [-0.015, 0.0, 0.015])
def test_an_outer_race_defect_ranks_bpfo_first_with_its_slip(seed, slip):
    r = rank(bearing_signal(order=ORDERS.bpfo, slip=slip, seed=seed))
    assert r.best is not None and r.best.family.name == 'BPFO'
    assert r.best.harmonics_found[:2] == (1, 2)
    assert r.best.fundamental_hz == pytest.approx(ORDERS.bpfo * 25.0 * (1 + slip), rel=0.003)
    assert r.best.slip == pytest.approx(slip, abs=0.003)


@pytest.mark.parametrize('seed', [0, 1])
def test_an_inner_race_defect_ranks_bpfi_first_with_shaft_rate_sidebands(seed):
    r = rank(bearing_signal(order=ORDERS.bpfi, slip=0.01, load_modulation=0.8, seed=seed))
    assert r.best.family.name == 'BPFI'
    assert r.best.modulation_hz == 25.0
    assert {'1-', '1+'} <= set(r.best.sidebands_found)
    no_mod = rank(bearing_signal(order=ORDERS.bpfi, slip=0.01, load_modulation=0.0, seed=seed))
    assert no_mod.best.family.name == 'BPFI'
    # The sidebands are evidence: with the load-zone modulation the score is higher.
    assert r.best.score > no_mod.best.score
    assert len(no_mod.best.sidebands_found) < len(r.best.sidebands_found)


def test_a_ball_family_is_modulated_by_the_cage_rate():
    assert modulation_hz(FAMILIES[2], FAMILIES, SPEEDS) is None  # BPFO: fixed defect
    bsf = next(f for f in FAMILIES if f.name == 'BSF')
    assert modulation_hz(bsf, FAMILIES, SPEEDS) == pytest.approx(ORDERS.ftf * 25.0)
    assert modulation_hz(bsf, [bsf], SPEEDS) is None
    assert modulation_hz(DEFAULT_FAMILIES[1], FAMILIES, SPEEDS) == pytest.approx(50.0 / 3.0)


def test_cage_lines_do_not_win_on_bpfo_lines():
    # BPFO = 8 FTF on this bearing: searched far enough, FTF would claim BPFO's lines.
    r = rank(bearing_signal(order=ORDERS.bpfo, slip=0.0, seed=4), n_harmonics=10)
    ftf = next(c for c in r.candidates if c.family.name == 'FTF')
    assert r.best.family.name == 'BPFO'
    assert 8 not in ftf.harmonics_found
    assert not ftf.eligible


def _spectrum_with_lines(lines_hz, *, df=0.25, n=20000, seed=0):
    rng = np.random.default_rng(seed)
    amp = np.abs(rng.standard_normal(n) + 1j * rng.standard_normal(n))
    for f in lines_hz:
        amp[int(round(f / df))] = 40.0
    return EnvelopeSpectrum(freqs_hz=np.arange(n) * df, amplitude=amp, resolution_hz=df)


def test_a_lone_1x_shaft_line_is_run_out_not_a_tooth_fault():
    r = score_candidates(_spectrum_with_lines([25.0]), DEFAULT_FAMILIES, SPEEDS,
                         max_freq_hz=1000.0, min_harmonics=1)
    pinion = next(c for c in r.candidates if c.family.name == 'pinion')
    assert pinion.harmonics_found == (1,)
    assert not pinion.eligible and 'run-out' in pinion.note
    assert r.best is None


def test_a_tooth_fault_comb_is_eligible_and_a_bearing_family_is_not():
    r = score_candidates(_spectrum_with_lines([25.0 * k for k in range(1, 8)]), FAMILIES,
                         SPEEDS, max_freq_hz=1000.0)
    assert r.best.family.name == 'pinion' and r.best.harmonics_found == (1, 2, 3)
    assert all(not c.eligible for c in r.candidates if c.family.name != 'pinion')


def test_noise_alone_gives_no_candidate_at_the_designed_false_alarm_rate():
    hits = 0
    for seed in range(40):
        r = score_candidates(_spectrum_with_lines([], seed=seed), FAMILIES, SPEEDS,
                             max_freq_hz=1000.0)
        hits += r.best is not None
    assert hits <= 1


def test_the_line_threshold_follows_the_number_of_bins_searched():
    # Rayleigh: P(A > c median) = 2**-(c**2); M bins, p per line.
    assert line_threshold(1, 1e-3) == pytest.approx(np.sqrt(np.log2(1e3)))
    assert line_threshold(100, 1e-3) > line_threshold(10, 1e-3) > line_threshold(1, 1e-3)
    rng = np.random.default_rng(0)
    a = np.abs(rng.standard_normal(200000) + 1j * rng.standard_normal(200000))
    c = line_threshold(1, 1e-2)
    assert np.mean(a > c * np.median(a)) == pytest.approx(1e-2, rel=0.15)


def test_candidates_serialise_their_evidence():
    r = rank(bearing_signal(order=ORDERS.bpfo, seed=0))
    d = r.best.to_dict()
    assert set(d) >= {'family', 'fundamental_hz', 'harmonics_found', 'sidebands_found', 'score'}
    assert d['family'] == 'BPFO' and d['harmonics_found'] == list(r.best.harmonics_found)
    assert r.runner_up is not None and r.runner_up.family.name != 'BPFO'


@pytest.mark.parametrize('kw,match', [
    ({'n_harmonics': 0}, r'n_harmonics=0 must be an integer in 1..50'),
    ({'min_harmonics': 4}, r'min_harmonics=4 must be an integer in 1..3'),
    ({'slip_tol': 0.2}, r'slip_tol=0.2 must be in \[0, 0.1\)'),
    ({'speed_tol': -0.1}, r'speed_tol=-0.1 must be in \[0, 0.1\)'),
    ({'p_false': 0.0}, r'p_false=0.0 must be a probability in \(0, 1\)'),
    ({'max_freq_hz': -1.0}, r'max_freq_hz=-1.0 must be a positive frequency'),
])
def test_bad_scoring_parameters_are_refused_naming_them(kw, match):
    spec = _spectrum_with_lines([])
    args = {'max_freq_hz': 1000.0, **kw}
    with pytest.raises(DiagnosisError, match=match):
        score_candidates(spec, FAMILIES, SPEEDS, **args)
    with pytest.raises(DiagnosisError, match='at least one FaultFamily'):
        score_candidates(spec, [], SPEEDS, max_freq_hz=1000.0)


def test_a_family_on_the_gear_shaft_is_searched_at_the_gear_rate():
    fam = FaultFamily('BPFO_g', ORDERS.bpfo, 'gear')
    x = bearing_signal(order=ORDERS.bpfo, shaft_hz=50.0 / 3.0, slip=0.0, seed=1)
    r = rank(x, families=(fam, FAMILIES[2]))
    assert r.best.family.name == 'BPFO_g'
    assert r.best.fundamental_hz == pytest.approx(ORDERS.bpfo * 50.0 / 3.0, rel=0.003)


@pytest.mark.parametrize('seed', [0, 1])
def test_a_ball_defect_ranks_bsf_first_on_its_even_harmonics_with_cage_sidebands(seed):
    # Both races struck once per spin revolution: strikes at 2 BSF, carried round at FTF.
    x = bearing_signal(order=2 * ORDERS.bsf, slip=-0.01, load_modulation=0.8,
                       modulation_hz=ORDERS.ftf * 25.0, seed=seed)
    r = rank(x)
    assert r.best is not None and r.best.family.name == 'BSF'
    assert {2, 4} <= set(r.best.harmonics_found)
    assert r.best.sidebands_found
    assert r.best.fundamental_hz == pytest.approx(ORDERS.bsf * 25.0 * 0.99, rel=0.005)


@pytest.mark.parametrize('n_bins', [1, 2, 3, 1000, 32_768, 32_769, 50_000])
def test_the_slip_surface_of_the_first_bins_is_the_whole_surfaces_first_bins(n_bins):
    # The slip and speed searches read the surface only below their highest line: its first
    # bins are the same numbers as the whole surface's, neighbours wrapping at bin 0.
    amp = np.abs(np.random.default_rng(n_bins).standard_normal(32_769)) ** 3
    amp[-1] = 10.0 * amp.max()  # bin 0's left neighbour, the largest bin
    whole = slip_log_amplitude(amp)
    part = slip_log_amplitude(amp, n_bins)
    assert part.shape == (min(n_bins, amp.size),)
    np.testing.assert_array_equal(part, whole[:n_bins])
