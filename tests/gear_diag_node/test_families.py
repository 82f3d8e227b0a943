import sys
from pathlib import Path

import numpy as np
import pytest

from gear_diag_node.dsp.envelope import envelope_spectrum
from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.families import (
    DEFAULT_FAMILIES,
    FaultFamily,
    estimate_speeds_from_mesh,
    match_families,
    parse_family,
    speeds_from_rpm,
)

sys.path.insert(0, str(Path(__file__).parent))
from gear_signals import gear_signal

FS = 16384.0


def impulse_envelope(f0, *, fs=FS, n=16384, width_s=0.0005, noise=0.02, seed=0):
    t = np.arange(n) / fs
    phase = (t * f0) % 1.0
    env = np.exp(-0.5 * ((phase - 0.3) / (width_s * f0)) ** 2)
    return 1.0 + env + noise * np.random.default_rng(seed).standard_normal(n)


def test_speeds_at_1500_rpm_are_the_papers():
    s = speeds_from_rpm(1500.0, 16, 24)
    assert (s.pinion_hz, s.mesh_hz, s.mesh_period_s) == (25.0, 400.0, 0.0025)
    assert s.gear_hz == pytest.approx(50.0 / 3.0)
    assert s.shaft_hz('gear') == s.gear_hz and s.teeth('gear') == 24


@pytest.mark.parametrize('rpm', [900.0, 1500.0, 4500.0])
def test_mesh_estimate_recovers_the_speed(rpm):
    x = gear_signal(fs_hz=FS, rpm=rpm, noise_std=0.3, seed=3)
    s = estimate_speeds_from_mesh(x, FS, 16, 24)
    assert s.source == 'mesh'
    assert s.pinion_hz == pytest.approx(rpm / 60.0, rel=2e-3)


def test_pinion_impulses_match_the_pinion_family_at_the_shaft_rate_not_the_mesh():
    spec = envelope_spectrum(impulse_envelope(25.0), FS)
    res = match_families(spec, DEFAULT_FAMILIES, speeds_from_rpm(1500.0), max_freq_hz=2000.0)
    assert res.best is not None and res.best.family.name == 'pinion'
    assert res.best.fundamental_hz == pytest.approx(25.0, abs=0.05)
    assert res.best.found == (1, 2, 3, 4, 5)
    gear = next(m for m in res.matches if m.family.name == 'gear')
    assert len(gear.found) < len(res.best.found)


def test_gear_impulses_match_the_gear_family():
    spec = envelope_spectrum(impulse_envelope(50.0 / 3.0), FS)
    res = match_families(spec, DEFAULT_FAMILIES, speeds_from_rpm(1500.0), max_freq_hz=2000.0)
    assert res.best.family.name == 'gear'
    assert res.best.fundamental_hz == pytest.approx(16.667, abs=0.05)


def test_a_user_bearing_family_is_matched_and_named():
    fams = (*DEFAULT_FAMILIES, parse_family('BPFO=3.57'))
    spec = envelope_spectrum(impulse_envelope(3.57 * 25.0), FS)
    res = match_families(spec, fams, speeds_from_rpm(1500.0), max_freq_hz=2000.0)
    assert res.best.family == FaultFamily('BPFO', 3.57, 'pinion')
    assert res.best.fundamental_hz == pytest.approx(89.25, abs=0.1)


def test_noise_matches_no_family():
    env = 1.0 + 0.1 * np.random.default_rng(5).standard_normal(16384)
    res = match_families(envelope_spectrum(env, FS), DEFAULT_FAMILIES, speeds_from_rpm(1500.0),
                         max_freq_hz=2000.0)
    assert res.best is None


def test_mesh_multiples_never_count_for_a_shaft_family():
    t = np.arange(16384) / FS
    env = 1.0 + 0.3 * np.cos(2 * np.pi * 400.0 * t)  # only the mesh line
    res = match_families(envelope_spectrum(env, FS), DEFAULT_FAMILIES,
                         speeds_from_rpm(1500.0), max_freq_hz=2000.0, n_harmonics=20)
    assert res.best is None
    assert res.mesh_snr > 100
    pinion = res.matches[0]
    assert 16 not in pinion.harmonics


def test_family_specs_parse_and_bad_ones_are_refused():
    assert parse_family('BPFI=5.43@gear') == FaultFamily('BPFI', 5.43, 'gear')
    assert parse_family(' FTF = 0.4 ').spec() == 'FTF=0.4@pinion'
    with pytest.raises(DiagnosisError, match="family 'BPFO' is not of the form NAME=ORDER"):
        parse_family('BPFO')
    with pytest.raises(DiagnosisError, match="order=-1.0 must be a positive"):
        parse_family('X=-1')
    with pytest.raises(DiagnosisError, match="shaft='idler' must be 'pinion' or 'gear'"):
        parse_family('X=1@idler')
    with pytest.raises(DiagnosisError, match='rpm=0.0 must be a positive'):
        speeds_from_rpm(0.0)
    with pytest.raises(DiagnosisError, match='teeth_pinion=2 must be an integer'):
        speeds_from_rpm(1500.0, 2, 24)


def test_mesh_estimate_is_not_fooled_by_a_strong_half_mesh_line():
    # Strong sidebands at f_m / 2 and 3 f_m / 2 (as a damaged gear may give) and weak upper
    # mesh harmonics make the half-mesh candidate win the harmonic sum; the fundamental's own
    # line, 5x weaker than the mesh line (the guard acts below 1/4), settles it.
    t = np.arange(16384 * 2) / FS
    fm = 400.0
    x = (4.0 * np.sin(2 * np.pi * fm * t) + 0.8 * np.sin(2 * np.pi * fm / 2 * t)
         + 0.8 * np.sin(2 * np.pi * 1.5 * fm * t) + 0.2 * np.sin(2 * np.pi * 2 * fm * t)
         + 0.15 * np.sin(2 * np.pi * 3 * fm * t))
    x += 0.01 * np.random.default_rng(0).standard_normal(t.size)
    s = estimate_speeds_from_mesh(x, FS, 16, 24)
    assert s.mesh_hz == pytest.approx(fm, rel=1e-3)
