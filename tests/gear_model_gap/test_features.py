"""Features of gear_model_gap: scale-free, shift-free, with their noise; errors named."""

import sys
from pathlib import Path

import numpy as np
import pytest

from gear_model_gap.errors import ModelGapError
from gear_model_gap.features import compute_features, feature_spec, shaft_modulation
from gear_sim_node.model import SimConfig, simulate

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / 'tools'))
import model_gap_hidden as hidden  # noqa: E402

FS = 65536.0
RPM = 4500.0


@pytest.fixture(scope='module')
def record():
    return simulate(SimConfig(rpm=RPM, duration_s=1.5, noise_std_ms2=5.0, seed=3)).a_py


@pytest.fixture(scope='module')
def spec():
    return feature_spec(FS, RPM / 60.0, 16, 24)


def test_segments_hold_whole_tooth_meshing_periods(spec):
    # 16/24 teeth: the same teeth mesh again after 3 pinion revolutions (40 ms at 4500 rpm).
    periods = spec.segment_s / (3 / (RPM / 60.0))
    assert periods == pytest.approx(round(periods))
    assert spec.segment_s >= 0.25


def test_features_do_not_change_with_the_gain_of_the_measurement_chain(record, spec):
    a = compute_features(record, spec)
    b = compute_features(3.7 * record, spec)
    np.testing.assert_allclose(a.values, b.values, atol=1e-9)


def test_a_time_shift_moves_every_feature_by_less_than_four_noise_units(record, spec):
    a = compute_features(record, spec)
    b = compute_features(np.roll(record, 1234)[2000:], spec)
    z = (a.values - b.values) / np.sqrt(a.errors ** 2 + b.errors ** 2 + 0.2 ** 2)
    assert np.max(np.abs(z)) < 4.0


def test_added_noise_lifts_the_floor_between_the_lines_not_the_line_ratios(record, spec):
    rng = np.random.default_rng(0)
    a = compute_features(record, spec)
    b = compute_features(record + rng.normal(0, 0.3 * record.std(), record.size), spec)
    med = [i for i, n in enumerate(a.names) if n.startswith('bandmed_')]
    lines = [i for i, n in enumerate(a.names) if n.startswith('line_')]
    line = [lines[int(np.argmax(a.values[lines]))]]  # the strongest mesh line
    assert np.all(b.values[med] - a.values[med] > 3.0)
    assert np.all(np.abs(b.values[line] - a.values[line]) < 1.0)


def test_a_short_record_is_refused_with_its_length(spec):
    with pytest.raises(ModelGapError, match='at least 4 segments'):
        compute_features(np.ones(1000), spec)


def test_a_constant_record_is_refused(spec):
    with pytest.raises(ModelGapError, match='constant'):
        compute_features(np.ones(200_000), spec)


def test_non_finite_samples_are_refused(spec):
    x = np.zeros(200_000)
    x[5] = np.nan
    with pytest.raises(ModelGapError, match='NaN or infinite'):
        compute_features(x, spec)


@pytest.mark.parametrize(('kwargs', 'match'), [
    ({'fs_hz': -1.0}, 'fs_hz=-1.0'),
    ({'pinion_hz': 0.0}, 'pinion_hz=0.0'),
    ({'teeth_pinion': 3}, r'teeth_pinion=3 is outside the expected range \[8, 400\]'),
    ({'fs_hz': 5000.0}, 'at least 3 are needed'),
])
def test_a_rig_that_cannot_be_analysed_is_refused_naming_the_value(kwargs, match):
    args = {'fs_hz': FS, 'pinion_hz': 75.0, 'teeth_pinion': 16, 'teeth_gear': 24, **kwargs}
    with pytest.raises(ModelGapError, match=match):
        feature_spec(args['fs_hz'], args['pinion_hz'], args['teeth_pinion'],
                     args['teeth_gear'])


@pytest.mark.parametrize(('rpm', 'spalled', 'shaft', 'depth', 'beta'), [
    (1500.0, (), 'gear', 0.2, 0.18), (3000.0, (0,), 'pinion', 0.4, 0.06),
    (4500.0, (), 'pinion', 0.1, 0.12), (4500.0, (0,), 'gear', 0.3, 0.0)])
def test_shaft_modulation_reads_an_eccentric_wheels_depth_and_index(rpm, spalled, shaft,
                                                                    depth, beta):
    # The wheel made by the independent generator (tools/model_gap_hidden.py); the reading
    # is the record's minus the plain model's (a spall modulates at the pinion rate too), and
    # holds under a gain change, a shift of the record and 5 % noise.
    fp = rpm / 60.0
    f_shaft = fp if shaft == 'pinion' else fp * 16 / 24
    spec = feature_spec(FS, fp, 16, 24)
    clean = simulate(SimConfig(rpm=rpm, duration_s=1.5, spalled_teeth=spalled)).a_py
    x = hidden.eccentric_wheel(clean, FS, f_shaft, 16 * fp, depth, 0.7, beta)
    x = x + 0.05 * np.std(x) * np.random.default_rng(5).standard_normal(x.size)
    own = shaft_modulation(clean, spec)
    other = 'gear' if shaft == 'pinion' else 'pinion'
    for y in (x, 8.0 * x, x[777:]):
        read = shaft_modulation(y, spec)
        assert read.harmonic >= 1
        assert read.pm_rad[shaft] == pytest.approx(beta, abs=0.01)
        assert read.pm_rad[other] == pytest.approx(own.pm_rad[other], abs=0.01)
        if not spalled:
            assert read.am_depth[shaft] == pytest.approx(depth, rel=0.05)
            assert read.significant('am', shaft) and not read.significant('am', other)
            assert not read.significant('pm', other)
        assert read.significant('pm', shaft) == (beta > 0)


@pytest.mark.parametrize('rpm', [1500.0, 3000.0, 4500.0])
def test_the_models_own_output_reads_no_significant_shaft_modulation(rpm):
    # The negative control: another seed and noise level, a gain; what the reading gives
    # must stay in its noise at both shafts, or it would start an eccentricity fit there.
    spec = feature_spec(FS, rpm / 60.0, 16, 24)
    for seed, noise in ((3, 0.0), (4, 0.05)):
        clean = simulate(SimConfig(rpm=rpm, duration_s=1.5, seed=seed)).a_py
        x = 2.5 * (clean + noise * np.std(clean)
                   * np.random.default_rng(seed).standard_normal(clean.size))
        read = shaft_modulation(x, spec)
        for shaft in ('pinion', 'gear'):
            assert not read.significant('pm', shaft)
            assert not read.significant('am', shaft)
