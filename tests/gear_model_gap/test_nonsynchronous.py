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

from gear_model_gap.features import (
    CONTAMINATION_Z,
    compute_features,
    feature_spec,
    line_view_contamination,
    nonsynchronous_excess,
    off_grid_lines,
    remove_nonsynchronous_lines,
)
from gear_model_gap.rig import RigModel
from gear_model_gap.workflow import RESOLUTION, run_model_gap
from gear_sim_node.model import SimConfig, simulate

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / 'tools'))
import model_gap_hidden as hidden  # noqa: E402

FS = 65536.0


def _sim(rpm: float, seed: int, noise_rel: float = 0.01, spalled=(), duration_s: float = 2.2
         ) -> np.ndarray:
    clean = simulate(SimConfig(rpm=rpm, fs_hz=FS, duration_s=0.5)).a_py
    return simulate(SimConfig(rpm=rpm, fs_hz=FS, duration_s=duration_s, seed=seed,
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


def _moved(x: np.ndarray, model: np.ndarray, spec) -> tuple[int, int]:
    """(line-view features moved beyond CONTAMINATION_Z noise units, line-view features)."""
    measured, modelled = compute_features(x, spec), compute_features(model, spec)
    shift = line_view_contamination(x, model, spec, measured, modelled,
                                    nonsynchronous_excess(x, model, spec).multiple)
    res = np.array([RESOLUTION[n.split('_')[0]] for n in measured.names])
    unit = np.sqrt(measured.errors ** 2 + modelled.errors ** 2 + res ** 2)
    views = np.array([n.split('_')[0] in ('line', 'sb') for n in measured.names])
    assert np.all(shift[~views] == 0.0)
    return int(np.count_nonzero(shift[views] > CONTAMINATION_Z * unit[views])), int(views.sum())


def test_the_line_views_of_the_models_own_output_are_not_taken_as_contaminated(rig):
    rpm, model, spec = rig
    for seed in (7, 8):
        for gain in (1.0, 100.0):
            moved, total = _moved(gain * _sim(rpm, seed), model, spec)
            assert moved <= 1, (seed, gain, moved)
    rng = np.random.default_rng(5)
    x = hidden.bearing_defect(_sim(rpm, 7), FS, rng, rpm / 60.0, 4.3, 0.5)
    moved, total = _moved(x, model, spec)
    assert moved >= total // 3, moved  # a bearing defect reaches many of them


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


def _rig(rpm: float, spalled=()) -> RigModel:
    clean = simulate(SimConfig(rpm=rpm, fs_hz=FS, duration_s=0.5)).a_py
    return RigModel(config=SimConfig(rpm=rpm, fs_hz=FS, spalled_teeth=spalled, seed=1,
                                     noise_std_ms2=0.01 * float(np.std(clean))),
                    sources=('test',))


@pytest.mark.parametrize(('rpm', 'order', 'level', 'seed', 'gain', 'spalled'), [
    (4500.0, 4.7, 0.6, 12, 1.0, ()), (1500.0, 3.6, 0.4, 3, 30.0, ()),
    (3000.0, 5.3, 0.8, 5, 1.0, (0,)), (1500.0, 4.2, 0.3, 8, 1.0, (0,))])
def test_a_bearing_defect_names_no_effect_and_is_reported_first(rpm, order, level, seed,
                                                                 gain, spalled):
    # The ringing moves every broadband view, so only the line views are compared; its
    # harmonics and jitter-smeared floor also reach the sidebands of the weak low mesh lines
    # (and the lines themselves), and those features are left out. Nothing of the library
    # is named: not a noise floor or a speed fluctuation (whose fill and smearing imitate
    # it), not an extra spall or an eccentricity (the library's own sideband makers).
    x = hidden.bearing_defect(_sim(rpm, 6, spalled=spalled), FS, np.random.default_rng(seed),
                              rpm / 60.0, order, level)
    res = run_model_gap(gain * x, FS, _rig(rpm, spalled))
    assert res.found == (), res.steps
    first = res.unexplained[0]
    assert first['feature'] == 'nonsynchronous_residual'
    assert 'impulsive' in first['where'] and 'moved by this content' in first['where']
    obj = res.to_dict()
    assert obj['moved_features'] and all(n.startswith(('line_', 'sb_'))
                                         for n in obj['moved_features'])
    assert obj['features_compared'] + len(obj['moved_features']) == sum(
        n.startswith(('line_', 'sb_')) for n in res.measured.names)


@pytest.mark.parametrize('rpm', [1500.0, 3000.0])
def test_a_structural_mode_under_a_bearing_defect_is_still_named(rpm):
    # The mode lifts the mesh lines around 5.2 kHz; the fit starts from the lines, since
    # the bands (where the bearing's 9 kHz ringing is) are not compared.
    x = hidden.structural_mode(_sim(rpm, 6), FS, 5200.0, 0.04, 6.0)
    x = hidden.bearing_defect(x, FS, np.random.default_rng(3), rpm / 60.0, 4.4, 0.4)
    res = run_model_gap(x, FS, _rig(rpm))
    assert res.found == ('transfer_path',), res.steps
    assert res.steps[0].params['natural_hz'] == pytest.approx(5200.0, rel=0.1)
    assert res.gap_final < res.gap_initial / 3


def test_an_eccentricity_under_a_bearing_defect_is_never_put_on_the_wrong_shaft():
    # With the sidebands the defect reaches left out, a pinion eccentricity (AM 0.5, PM
    # 0.1 rad) is still named on the pinion (from its phase part, on the strong lines); a
    # gear eccentricity of depth 0.3 is not named at all (its sidebands are where the
    # defect's content is; the previous code named it on the pinion).
    rpm = 3000.0
    for shaft, shaft_hz, depth, pm in (('pinion', rpm / 60.0, 0.5, 0.1),
                                       ('gear', rpm / 60.0 / 1.5, 0.3, 0.05)):
        x = hidden.eccentric_wheel(_sim(rpm, 6), FS, shaft_hz, 16 * rpm / 60.0, depth, 0.4, pm)
        x = hidden.bearing_defect(x, FS, np.random.default_rng(5 if shaft == 'gear' else 3),
                                  rpm / 60.0, 4.3 if shaft == 'gear' else 4.4,
                                  0.3 if shaft == 'gear' else 0.4)
        res = run_model_gap(x, FS, _rig(rpm))
        named = [s.variant for s in res.steps if s.effect == 'eccentricity']
        assert set(named) <= {shaft}, res.steps
        if shaft == 'pinion':
            assert named == ['pinion'], res.steps


@pytest.mark.parametrize(('rpm', 'f_line', 'level', 'noise_rel', 'gain'), [
    (3000.0, 521.587, 0.23, 0.0, 1.0), (1500.0, 713.3, 0.3, 0.0, 40.0),
    (4500.0, 2417.9, 0.1, 0.01, 1.0), (3000.0, 1307.3, 0.5, 0.05, 0.2)])
def test_a_removed_line_leaves_nothing_beside_the_machines_own_lines(rpm, f_line, level,
                                                                     noise_rel, gain):
    # The removal fits the line with its frequency by least squares weighted by a Hann
    # window: unweighted, the leakage of the machine's lines a few tens of bins away biased
    # it, and on a noise-free record the rest (7e-3 of a line at 0.23 of the RMS) was three
    # times the machine's content in its band, where a transfer path was then fitted
    # (model-gap study case 195). Each line is off every grid the test of synchronism
    # averages on (multiples of a half and of a third of the hunting rate) by > 1 Hz.
    machine = gain * _sim(rpm, 4, noise_rel)
    x = hidden.interference_lines(machine, FS, f_line, level)
    spec = feature_spec(FS, rpm / 60.0, 16, 24)
    cleaned, lines, _ = remove_nonsynchronous_lines(x, _sim(rpm, 1, noise_rel), spec)
    assert len(lines) == 2  # the line and its second harmonic
    assert lines[0]['freq_hz'] == pytest.approx(f_line, abs=1e-3)  # bins are 0.45 Hz
    assert lines[1]['freq_hz'] == pytest.approx(2 * f_line, abs=2e-3)
    line_rms = float(np.std(x - machine))
    # Without noise nothing is left; with it, what the noise under the two lines makes of
    # their four fitted amplitudes (Hann-weighted: variance 1.94 sigma^2 / N each), 4x.
    sigma = noise_rel * float(np.std(machine))
    floor = 4.0 * sigma * np.sqrt(4.0 * 1.94 / x.size / 2.0)
    assert float(np.std(cleaned - machine)) < max(1e-6 * line_rms, floor)


def test_a_line_removed_from_a_noise_free_record_names_no_effect():
    rpm = 3000.0
    x = hidden.interference_lines(_sim(rpm, 4, 0.0), FS, 521.587, 0.23)
    rig = RigModel(config=SimConfig(rpm=rpm, fs_hz=FS, seed=1), sources=('test',))
    res = run_model_gap(x, FS, rig)
    assert res.found == ()
    assert res.unexplained[0]['feature'] == 'nonsynchronous_line'


def test_the_line_fit_keeps_its_start_where_there_is_no_line():
    # Gauss-Newton on noise alone may run anywhere; the fit stays within a record bin.
    from gear_model_gap.features import _fitted_sinusoid

    t = np.arange(int(2.2 * FS)) / FS
    for seed in range(5):
        noise = np.random.default_rng(seed).standard_normal(t.size)
        f, line = _fitted_sinusoid(noise, t, 713.3)
        assert abs(f - 713.3) <= 1.0 / 2.2
        assert np.all(np.isfinite(line)) and float(np.std(line)) < 0.05


@pytest.mark.parametrize(('rpm', 'noise_rel', 'spalled'), [
    (1500.0, 0.05, ()), (3000.0, 0.01, (0,)), (4500.0, 0.0, ())])
def test_a_line_within_a_bin_of_the_shaft_grid_is_found_by_its_frequency(rpm, noise_rel,
                                                                          spalled):
    # Less than a record bin (1 / 2.2 s = 0.45 Hz) from a multiple of the hunting rate (a
    # third of the pinion rate), a line's phase turns by less than a cycle over the record:
    # the synchronous average keeps most of it, its residual is small and its kurtosis near
    # 3, and the kurtosis test did not see it (model-gap study cases 193 and 207 named a
    # noise floor and a transfer path for such lines). Its frequency does tell it, a
    # strong line's far more precisely than a bin. At 1/8 to 0.4 of a bin either side, any
    # gain, on the model's own output with the noise the model knows, and with a nominal
    # rate 0.2 % off the record's (the grid is read from the record's own mesh line).
    model = _sim(rpm, 1, noise_rel, spalled)
    machine = _sim(rpm, 4, noise_rel, spalled)
    hunting = rpm / 60.0 / 3.0
    for k, bins, level, gain, speed_error in ((41, 0.25, 0.12, 1.0, 1.0),
                                              (16, -0.4, 0.3, 30.0, 1.002),
                                              (29, 0.125, 0.2, 0.05, 0.998)):
        spec = feature_spec(FS, rpm / 60.0 * speed_error, 16, 24)
        f_line = k * hunting + bins / 2.2
        x = gain * hidden.interference_lines(machine, FS, f_line, level)
        _, lines, _ = remove_nonsynchronous_lines(x, model, spec)
        found = sorted(ln['freq_hz'] for ln in lines if ln['test'] == 'off_grid')
        assert len(found) == 2, (k, bins, lines)  # the line and its second harmonic
        assert found[0] == pytest.approx(f_line, abs=2e-3)
        assert found[1] == pytest.approx(2 * f_line, abs=4e-3)


def test_the_workflow_names_nothing_for_a_line_next_to_a_gear_harmonic():
    # Study case 207's kind (a transfer path was named): 1500 rpm, 5 % noise, a line a
    # quarter of a bin above gear order 8, another seed and level.
    rpm = 1500.0
    x = hidden.interference_lines(_sim(rpm, 9, 0.05), FS, 16 * rpm / 180.0 + 0.11, 0.15)
    clean = simulate(SimConfig(rpm=rpm, fs_hz=FS, duration_s=0.5)).a_py
    rig = RigModel(config=SimConfig(rpm=rpm, fs_hz=FS, seed=1,
                                    noise_std_ms2=0.05 * float(np.std(clean))),
                   sources=('test',))
    res = run_model_gap(x, FS, rig)
    assert res.found == (), res.steps
    assert res.unexplained[0]['feature'] == 'nonsynchronous_line'
    assert '133.4 Hz' in res.unexplained[0]['where']


@pytest.mark.parametrize(('rpm', 'noise_rel', 'spalled'), [
    (1500.0, 0.0, ()), (1500.0, 0.01, (0,)), (3000.0, 0.05, (0,)), (4500.0, 0.0, (0,)),
    (4500.0, 0.01, ())])
def test_the_models_own_output_has_no_line_off_the_grid(rpm, noise_rel, spalled):
    # The simulator's record holds lines off the grid: the aliases fs - k f_m of its mesh
    # harmonics (fs is no multiple of the hunting rate). They come in families that share
    # their distance from the grid, and the model has them too; neither is an interference.
    # Another seed, another length (so a noise-free record is not the model's samples), any
    # gain.
    spec = feature_spec(FS, rpm / 60.0, 16, 24)
    model = _sim(rpm, 1, noise_rel, spalled)
    for seed, duration_s, gain in ((7, 2.2, 1.0), (8, 2.0, 300.0)):
        x = gain * _sim(rpm, seed, noise_rel, spalled, duration_s)
        assert off_grid_lines(x, model, spec) == []
        _, lines, _ = remove_nonsynchronous_lines(x, model, spec)
        assert lines == []


@pytest.mark.parametrize(('rpm', 'freq_hz', 'depth'), [
    (1500.0, 0.6, 0.004), (1500.0, 6.9, 0.006), (3000.0, 3.8, 0.026), (4500.0, 9.96, 0.0057)])
def test_a_speed_fluctuations_sidebands_are_not_taken_for_interference(rpm, freq_hz, depth):
    # Its sidebands c +- n f_v are discrete lines off the grid (they are the effect the
    # workflow fits); a deep one at 4500 rpm makes a sideband the most prominent line near
    # a mesh harmonic (study case 126), so the grid read from it is itself off.
    spec = feature_spec(FS, rpm / 60.0, 16, 24)
    x = hidden.speed_variation(_sim(rpm, 6, 0.01, (0,)), FS, freq_hz, depth, 1.0)
    _, lines, _ = remove_nonsynchronous_lines(x, _sim(rpm, 1, 0.01, (0,)), spec)
    assert [ln for ln in lines if ln['test'] == 'off_grid'] == []


def test_a_wandering_line_is_not_a_discrete_line():
    # A line whose frequency wanders by +-1 Hz at 0.3 Hz (another machine whose speed is not
    # steady) is a smeared peak, not a sinusoid: one fitted sinusoid does not take it out,
    # and it is not subtracted as one. The same line held steady is.
    rpm = 3000.0
    spec = feature_spec(FS, rpm / 60.0, 16, 24)
    machine, model = _sim(rpm, 6, 0.01), _sim(rpm, 1, 0.01)
    t = np.arange(machine.size) / FS
    amp = 0.3 * np.sqrt(2.0) * float(np.std(machine))
    for deviation_hz, expected in ((1.0, 0), (0.0, 1)):
        phase = 2 * np.pi * 713.3 * t + deviation_hz / 0.3 * np.sin(2 * np.pi * 0.3 * t)
        lines = off_grid_lines(machine + amp * np.sin(phase), model, spec)
        assert len(lines) == expected, (deviation_hz, lines)
