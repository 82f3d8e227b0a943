"""phase_modulation_line: a speed fluctuation moves the angle of every mesh harmonic alike.

Properties, on records from the simulator with effects from the independent generator
(tools/model_gap_hidden.py): a speed fluctuation is found at its frequency whatever its
phase and the gain; the model's own output (other seeds, with noise) shows no line; an
additive component (an interference line, a bearing defect) is never taken for a speed.
"""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from gear_model_gap.features import feature_spec, phase_modulation_line
from gear_model_gap.rig import RigModel
from gear_model_gap.workflow import run_model_gap
from gear_sim_node.model import SimConfig, simulate

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / 'tools'))
import model_gap_hidden as hidden  # noqa: E402

FS = 65536.0


def _record(rpm: float, seed: int, noise_rel: float = 0.01) -> np.ndarray:
    clean = simulate(SimConfig(rpm=rpm, fs_hz=FS, duration_s=2.2, seed=seed)).a_py
    noise = noise_rel * float(np.std(clean))
    return simulate(SimConfig(rpm=rpm, fs_hz=FS, duration_s=2.2, seed=seed,
                              noise_std_ms2=noise)).a_py


def _spec(rpm: float):
    return feature_spec(FS, rpm / 60.0, 16, 24)


@pytest.mark.parametrize(('rpm', 'freq_hz', 'depth', 'phase'), [
    (1500.0, 1.8, 0.005, 0.3), (3000.0, 2.0, 0.01, -2.0), (4500.0, 6.3, 0.004, 1.2),
    (4500.0, 3.1, 0.02, 0.8)])
def test_a_speed_fluctuation_is_found_at_its_frequency_and_called_a_speed(rpm, freq_hz, depth,
                                                                        phase):
    x = hidden.speed_variation(_record(rpm, 5), FS, freq_hz, depth, phase)
    for gain in (1.0, 1e3):
        line = phase_modulation_line(gain * x, _spec(rpm))
        assert line.speed_like, line.reason
        # Hann bins of 0.47 Hz; the frequency is read between them, and the phase of the
        # speed from the wobble's sinusoid at that frequency.
        assert line.freq_hz == pytest.approx(freq_hz, abs=0.08)
        assert abs(math.remainder(line.phase_rad - phase, 2 * math.pi)) < 0.15
        beta = depth * 16 * rpm / 60.0 / freq_hz
        # Read low when the modulation is deeper than the tracker's pass band; never high.
        assert beta / 4.0 < line.beta_rad < beta * 1.5


@pytest.mark.parametrize(('rpm', 'freq_hz', 'depth', 'phase'), [(4500.0, 2.4, 0.018, 0.53),
                                                               (3000.0, 1.2, 0.03, 1.0)])
def test_a_speed_fluctuation_deeper_than_the_tracker_follows_is_still_a_speed(
        rpm, freq_hz, depth, phase):
    # beta_1 = 9-20 rad: a high harmonic (16, 9) deviates by k beta_1 f_v, far beyond the
    # quarter gear rate the tracker follows, and reads the line 10-25x low; the others agree.
    # At 20 rad every harmonic reads low: 3x, 4x and 9x gave 13x, 10x and 25x low on the
    # simulator's periodic steady state (within 6x on the integration before it, a record
    # ~1e-5 of its RMS away): the index of a modulation this deep is only a start, never high.
    x = hidden.speed_variation(_record(rpm, 6), FS, freq_hz, depth, phase)
    line = phase_modulation_line(x, _spec(rpm))
    assert line.speed_like, line.reason
    beta = depth * 16 * rpm / 60.0 / freq_hz
    assert beta / 15.0 < line.beta_rad < beta * 1.5  # read low when this deep


def test_an_index_read_in_full_holds_the_true_one_within_the_fits_narrow_starts():
    # Where harmonic 1 and another read the index alike at the top, the speed fit starts at
    # 0.8-1.25 times it only (SPEED_START_DEPTH_FACTORS_READ), so the true index must lie
    # there; a modulation read low, or by one harmonic only, gives no such reading (beta_1
    # from 0.76 to 20 rad, up to 16 harmonics' deviations beyond the tracker's band).
    from gear_model_gap.effects import SPEED_START_DEPTH_FACTORS_READ as narrow
    read_in_full = 0
    for rpm, freq_hz, depth, phase, seed in [
            (1500.0, 1.8, 0.005, 0.3, 5), (3000.0, 2.0, 0.01, -2.0, 5),
            (4500.0, 6.3, 0.004, 1.2, 5), (4500.0, 3.1, 0.02, 0.8, 5),
            (4500.0, 2.4, 0.018, 0.53, 6), (3000.0, 1.2, 0.03, 1.0, 6),
            (3000.0, 7.97, 0.0188, 1.42, 6), (1500.0, 4.79, 0.015, 2.57, 6),
            (1500.0, 2.82, 0.0099, -0.71, 6), (1500.0, 2.82, 0.0099, -0.71, 7)]:
        x = hidden.speed_variation(_record(rpm, seed), FS, freq_hz, depth, phase)
        line = phase_modulation_line(x, _spec(rpm))
        beta = depth * 16 * rpm / 60.0 / freq_hz
        if line.full_index_rad:
            read_in_full += 1
            assert min(narrow) <= beta / line.full_index_rad <= max(narrow), line
        assert line.full_index_rad <= max(line.checked.values(), default=0.0)
    assert read_in_full >= 4  # the others start from the wide grid


@pytest.mark.parametrize(('rpm', 'freq_hz', 'depth', 'phase', 'seed'), [
    (1500.0, 0.5, 0.004, -0.5, 3), (3000.0, 0.9, 0.006, -2.2, 6),
    (4500.0, 0.75, 0.005, 0.2, 7), (4500.0, 1.3, 0.01, -1.0, 8)])
def test_a_line_of_few_cycles_is_read_by_its_least_squares_sinusoid(rpm, freq_hz, depth, phase,
                                                                    seed):
    # 0.9-2.4 cycles of the speed in the 1.84-s wobble: the Hann peak lands at the first bin
    # searched or beside it (1.63 Hz for 0.5 Hz, index read 3x low) and the speed fit
    # stayed there (study cases 52 and 108, gap 7.07 -> 3.16 and 2.76 -> 1.24). The
    # sinusoid fitted beside a linear trend reads the line, whatever the noise and gain.
    beta = depth * 16 * rpm / 60.0 / freq_hz
    hann_off = []
    for noise, gain in ((0.01, 1.0), (0.05, 1e3)):
        x = gain * hidden.speed_variation(_record(rpm, seed, noise), FS, freq_hz, depth,
                                          phase)
        line = phase_modulation_line(x, _spec(rpm))
        assert line.speed_like, line.reason
        assert line.sine_fit, line
        f_s, beta_s, phi_s = line.sine_fit
        assert f_s == pytest.approx(freq_hz, abs=0.02)
        if noise < 0.05:
            assert beta_s == pytest.approx(beta, rel=0.05)
        else:  # 9.2 rad at 5 % noise: the tracker itself reads the deep one low (7.0)
            assert beta / 1.5 < beta_s < 1.05 * beta
        assert abs(math.remainder(phi_s - phase, 2 * math.pi)) < 0.1
        assert line.freq_hz > 0.2  # the Hann reading stays in the searched range
        hann_off.append(abs(line.freq_hz - freq_hz))
    if freq_hz < 1.0:
        assert min(hann_off) > 0.2  # what the sinusoid is there for


def test_a_line_of_many_cycles_has_no_sine_fit():
    x = hidden.speed_variation(_record(3000.0, 5), FS, 4.4, 0.01, 0.7)
    line = phase_modulation_line(x, _spec(3000.0))
    assert line.speed_like and line.sine_fit == ()


@pytest.mark.parametrize('rpm', [1500.0, 3000.0, 4500.0])
def test_the_models_own_output_holds_no_speed_line(rpm):
    for seed in (3, 11):
        assert not phase_modulation_line(_record(rpm, seed), _spec(rpm)).speed_like


@pytest.mark.parametrize(('rpm', 'kind'), [(1500.0, 'line'), (3000.0, 'line'),
                                           (4500.0, 'bearing'), (3000.0, 'bearing')])
def test_an_additive_component_is_never_taken_for_a_speed(rpm, kind):
    rng = np.random.default_rng(9)
    fm = 16 * rpm / 60.0
    for level in (0.1, 0.5):
        x = _record(rpm, 4)
        if kind == 'line':
            # Close to the mesh line, where it disturbs the tracked phase most.
            y = hidden.interference_lines(x, FS, 0.985 * fm, level)
        else:
            y = hidden.bearing_defect(x, FS, rng, rpm / 60.0, 4.4, 2 * level)
        assert not phase_modulation_line(y, _spec(rpm)).speed_like


@pytest.mark.parametrize(('rpm', 'order', 'level', 'seed'), [
    (3000.0, 5.3, 0.8, 5), (1500.0, 4.053, 0.68, 5), (4500.0, 3.7, 0.9, 2)])
def test_a_bearing_defect_burying_the_tracked_harmonics_is_not_a_speed(rpm, order, level,
                                                                       seed):
    # The weak low mesh harmonics are buried under the ringing of jittered impulses, whose
    # timing wanders like a speed of its own: every tracked harmonic reads the same index
    # (about 1 rad at 1.5 Hz). The strongest mesh line stays sharp, which no speed
    # fluctuation of that index allows (1 - J0(k beta_1)^2 of it would be in sidebands).
    x = hidden.bearing_defect(_record(rpm, 6), FS, np.random.default_rng(seed), rpm / 60.0,
                              order, level)
    for gain in (1.0, 1e3):
        line = phase_modulation_line(gain * x, _spec(rpm))
        assert not line.speed_like, line


def test_without_a_speed_line_no_speed_fluctuation_is_fitted():
    rpm = 4500.0
    x = hidden.interference_lines(_record(rpm, 4), FS, 0.6 * 16 * rpm / 60.0, 0.4)
    noise = 0.01 * float(np.std(simulate(SimConfig(rpm=rpm, duration_s=0.5)).a_py))
    rig = RigModel(config=SimConfig(rpm=rpm, fs_hz=FS, noise_std_ms2=noise, seed=1),
                   sources=('test',))
    res = run_model_gap(x, FS, rig, effects=['speed_fluctuation'])
    assert res.steps == ()
    assert res.unexplained  # the line is reported, not absorbed
