"""nonsynchronous_excess: what the record holds beyond the model that is not locked to the shafts.

Properties on simulator records with effects from the independent generator
(tools/model_gap_hidden.py): the model's own output (another seed) has no excess; added
Gaussian noise of any colour is a Gaussian excess; a bearing-defect impulse train is an
impulsive one and an interference line a tonal one at its frequency, whatever the gain and a
small speed error of the nominal rate; the workflow then does not name a noise floor for
them and reports where they are.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

from gear_model_gap.features import feature_spec, nonsynchronous_excess
from gear_model_gap.rig import RigModel
from gear_model_gap.workflow import run_model_gap
from gear_sim_node.model import SimConfig, simulate

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / 'tools'))
import model_gap_hidden as hidden  # noqa: E402

FS = 65536.0


def _sim(rpm: float, seed: int, noise_rel: float = 0.01, spalled=()) -> np.ndarray:
    clean = simulate(SimConfig(rpm=rpm, fs_hz=FS, duration_s=0.5)).a_py
    return simulate(SimConfig(rpm=rpm, fs_hz=FS, duration_s=2.2, seed=seed,
                              spalled_teeth=spalled,
                              noise_std_ms2=noise_rel * float(np.std(clean)))).a_py


@pytest.fixture(scope='module', params=[1500.0, 4500.0])
def rig(request):
    rpm = request.param
    return rpm, _sim(rpm, 1), feature_spec(FS, rpm / 60.0, 16, 24)


def test_the_models_own_output_has_no_excess(rig):
    rpm, model, spec = rig
    for seed in (7, 8):
        assert nonsynchronous_excess(_sim(rpm, seed), model, spec).kind == 'none'


@pytest.mark.parametrize('colour', ['white', 'pink', 'red'])
def test_added_gaussian_noise_is_a_gaussian_excess(rig, colour):
    rpm, model, spec = rig
    rng = np.random.default_rng(3)
    x = hidden.measurement_noise(_sim(rpm, 5), rng, 10.0, colour)
    for gain in (1.0, 250.0):
        e = nonsynchronous_excess(gain * x, model, spec)
        assert e.kind == 'gaussian', e
        assert abs(e.kurtosis - 3.0) < 0.3


def test_a_bearing_defect_is_impulsive_and_a_line_is_tonal_at_its_frequency(rig):
    rpm, model, spec = rig
    rng = np.random.default_rng(4)
    fm = 16 * rpm / 60.0
    for speed_error in (1.0, 1.002):  # the record 0.2 % faster than the nominal rate
        spec_used = feature_spec(FS, rpm / 60.0 * speed_error, 16, 24)
        x = _sim(rpm, 6)
        e = nonsynchronous_excess(hidden.bearing_defect(x, FS, rng, rpm / 60.0, 4.3, 0.5),
                                  model, spec_used)
        assert e.kind == 'impulsive', e
        f_line = 0.55 * fm
        e = nonsynchronous_excess(hidden.interference_lines(x, FS, f_line, 0.3), model,
                                  spec_used)
        assert e.kind == 'tonal', e
        assert e.line_hz == pytest.approx(f_line, abs=1.0)


def test_the_workflow_names_no_noise_floor_for_a_line_and_says_where_it_is():
    rpm = 4500.0
    # 713.3 Hz: not a multiple of the 25 Hz hunting rate (a line on that grid is synchronous).
    x = hidden.interference_lines(_sim(rpm, 6), FS, 713.3, 0.3)
    clean = simulate(SimConfig(rpm=rpm, fs_hz=FS, duration_s=0.5)).a_py
    rig = RigModel(config=SimConfig(rpm=rpm, fs_hz=FS, noise_std_ms2=0.01 * float(
        np.std(clean)), seed=1), sources=('test',))
    res = run_model_gap(x, FS, rig, effects=['noise_floor', 'transfer_path'])
    assert 'noise_floor' not in res.found
    first = res.unexplained[0]
    assert first['view'] == 'residual'  # the line, removed and reported
    assert '713.3 Hz' in first['where']


def test_a_bearing_defect_is_reported_as_impulsive_content_first():
    rpm = 4500.0
    rng = np.random.default_rng(12)
    x = hidden.bearing_defect(_sim(rpm, 6), FS, rng, rpm / 60.0, 4.7, 0.6)
    clean = simulate(SimConfig(rpm=rpm, fs_hz=FS, duration_s=0.5)).a_py
    rig = RigModel(config=SimConfig(rpm=rpm, fs_hz=FS, noise_std_ms2=0.01 * float(
        np.std(clean)), seed=1), sources=('test',))
    res = run_model_gap(x, FS, rig)
    # The ringing moves every broadband view; only the line views are compared. Neither a
    # noise floor nor a speed fluctuation (whose fill and smearing imitate it) is named; the
    # line views can still take it for the library's own impulsive fault (here an extra
    # spall: the study page counts how often).
    assert not {'noise_floor', 'speed_fluctuation'} & set(res.found)
    first = res.unexplained[0]
    assert first['feature'] == 'nonsynchronous_residual'
    assert 'impulsive' in first['where']
