"""run_model_gap: negative control, hidden effects from the independent generator, errors.

The hidden effects come from tools/model_gap_hidden.py (written from the physical
definitions, not from gear_model_gap.effects). 4500 rpm keeps the simulations short.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

from gear_model_gap.errors import ModelGapError
from gear_model_gap.rig import RigModel
from gear_model_gap.workflow import run_model_gap
from gear_sim_node.model import SimConfig, simulate

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / 'tools'))
import model_gap_hidden as hidden  # noqa: E402

FS = 65536.0
RPM = 4500.0


def _rig(noise: float = 0.0) -> RigModel:
    return RigModel(config=SimConfig(rpm=RPM, fs_hz=FS, noise_std_ms2=noise, seed=1),
                    sources=('test',))


@pytest.fixture(scope='module')
def clean():
    return simulate(SimConfig(rpm=RPM, fs_hz=FS, duration_s=1.7)).a_py


def test_the_models_own_output_with_another_seed_and_length_names_no_effect():
    noise = 0.02 * float(np.std(simulate(SimConfig(rpm=RPM, duration_s=0.5)).a_py))
    data = simulate(SimConfig(rpm=RPM, fs_hz=FS, duration_s=1.9, noise_std_ms2=noise,
                              seed=77)).a_py
    res = run_model_gap(data, FS, _rig(noise), model_duration_s=1.5)
    assert res.steps == ()
    assert res.gap_final < 2.0
    assert res.verdict.startswith('no missing effect found')


def test_a_hidden_structural_mode_is_named_first_with_its_frequency(clean):
    data = hidden.structural_mode(clean, FS, 14_100.0, 0.04, 6.0)
    res = run_model_gap(data, FS, _rig(), effects=['transfer_path', 'noise_floor',
                                                   'eccentricity', 'speed_fluctuation'])
    assert res.found[0] == 'transfer_path'
    assert res.steps[0].params['natural_hz'] == pytest.approx(14_100.0, rel=0.1)
    assert res.gap_final < res.gap_initial / 3.0


def test_a_hidden_gear_eccentricity_names_the_gear_shaft(clean):
    data = hidden.eccentric_wheel(clean, FS, RPM / 60.0 * 16 / 24, RPM / 60.0 * 16, 0.3, 0.4)
    res = run_model_gap(data, FS, _rig(), effects=['transfer_path', 'noise_floor',
                                                   'eccentricity', 'speed_fluctuation'])
    assert res.found[0] == 'eccentricity'
    assert res.steps[0].variant == 'gear'
    assert res.steps[0].params['depth'] == pytest.approx(0.3, rel=0.2)
    assert res.gap_final < res.gap_initial / 3.0


@pytest.mark.parametrize('pm_index', [0.06, 0.12])
def test_an_eccentricity_that_also_shifts_the_mesh_timing_is_fitted_with_its_phase_part(
        pm_index):
    # The sideband features hold the phase-modulation index through its power: a fit started
    # at index 0 has a zero derivative there and stayed (3000 rpm: index 0, a noise floor
    # named first at 0.06, gap left at 10-40; model-gap study cases 99 and 107).
    # 1 % measurement noise, known to the model: noise-free, the two warps' numerical
    # difference (the effect's band-limited reader, -53 dB) is many noise units in the floor
    # between the lines once the model has nothing there (the simulator's periodic steady
    # state, exactly mesh-periodic when healthy), and a transfer path of gain 7 at 512 Hz was
    # fitted to it after the right eccentricity (docs/model_gap.md, Limits).
    rpm = 3000.0
    clean = simulate(SimConfig(rpm=rpm, fs_hz=FS, duration_s=1.7)).a_py
    noise = 0.01 * float(np.std(clean))
    data = hidden.eccentric_wheel(clean, FS, rpm / 60.0, rpm / 60.0 * 16, 0.3, 0.7, pm_index)
    data = data + np.random.default_rng(2).normal(0.0, noise, data.size)
    rig = RigModel(config=SimConfig(rpm=rpm, fs_hz=FS, seed=1, noise_std_ms2=noise),
                   sources=('test',))
    res = run_model_gap(data, FS, rig, effects=['transfer_path', 'noise_floor',
                                                'eccentricity', 'speed_fluctuation'])
    assert res.found == ('eccentricity',) and res.steps[0].variant == 'pinion'
    assert res.steps[0].params['pm_index_rad'] == pytest.approx(pm_index, rel=0.2)
    assert res.steps[0].params['depth'] == pytest.approx(0.3, rel=0.1)
    assert res.gap_final < res.gap_initial / 10.0


def test_an_unknown_effect_id_is_refused_naming_the_library(clean):
    with pytest.raises(ModelGapError, match=r"effects=\['runout'\] are not in the library"):
        run_model_gap(clean, FS, _rig(), effects=['runout'])


def test_a_model_duration_out_of_range_is_refused(clean):
    with pytest.raises(ModelGapError, match=r'model_duration_s=0.1 is outside'):
        run_model_gap(clean, FS, _rig(), model_duration_s=0.1)


def test_evidence_is_the_plain_bic_decrease_when_the_fit_reaches_the_noise():
    from gear_model_gap.workflow import _evidence

    n = 70
    assert _evidence(500.0, 60.0, 2, 0, n) == pytest.approx(440.0 - 2 * np.log(n))


def test_evidence_shrinks_by_the_overdispersion_of_a_fit_that_stays_far_off():
    from gear_model_gap.workflow import _evidence

    n = 70
    # chi^2 680 over 68 degrees of freedom: c-hat = 10, so a drop of 100 counts as 10.
    assert _evidence(780.0, 680.0, 2, 0, n) == pytest.approx(10.0 - 2 * np.log(n))


def test_a_pair_fitted_one_after_the_other_is_refitted_together():
    # Forward selection fits the first effect without the second: a gear eccentricity fitted
    # before the transmission error the record also lacks settled at a compromise (study
    # case 152: depth 0.17 and mesh-timing index 0.25 for 0.22 and 0.18, the TE scale 1.56
    # for 2.42, gap 41 -> 18; on this record the TE was not named at all). The index now
    # also starts where the record's demodulated mesh harmonic reads it, and the backfit
    # refits the eccentricity once the TE is in. The study's conditions: 2.2 s, 1 % noise.
    rms = float(np.std(simulate(SimConfig(rpm=RPM, fs_hz=FS, duration_s=2.2)).a_py))
    base = SimConfig(rpm=RPM, fs_hz=FS, duration_s=2.2, noise_std_ms2=0.01 * rms, seed=3)
    a1 = base.pair.te_amplitude_m
    changed = hidden.simulate_changed(base, **{'pair.te_amplitude_m': 2.4 * a1,
                                               'extensions.te_harmonics_m': (0.4 * a1,
                                                                             0.4 * a1)})
    data = hidden.eccentric_wheel(changed, FS, RPM / 60.0 * 16 / 24, RPM / 60.0 * 16,
                                  0.22, 0.95, 0.18)
    res = run_model_gap(data, FS, _rig(0.01 * rms),
                        effects=['transfer_path', 'noise_floor', 'eccentricity',
                                 'transmission_error'])
    assert res.found == ('eccentricity', 'transmission_error')
    ecc, te = res.steps
    assert ecc.variant == 'gear'
    assert ecc.params['depth'] == pytest.approx(0.22, rel=0.1)
    assert ecc.params['pm_index_rad'] == pytest.approx(0.18, rel=0.1)
    assert te.params['te_scale'] == pytest.approx(2.4, rel=0.1)
    assert te.refitted == ('eccentricity:gear',)
    assert te.gap_fitted is not None and te.gap_after < te.gap_fitted
    assert res.gap_final < res.gap_initial / 10.0
    reported = res.to_dict()['steps']
    assert reported[0]['gap_fitted'] is None and reported[0]['refitted'] == []
    assert reported[1]['refitted'] == ['eccentricity:gear']
    assert reported[1]['gap_fitted'] > reported[1]['gap_after'] == res.gap_final


def test_a_mode_behind_a_spall_the_model_lacks_starts_where_it_lifts_the_mesh_lines():
    # A spall the model does not have lifts the band levels around 4.8 kHz too; started only
    # from the bands, the mode (5.7 kHz, the 7th mesh harmonic at 3000 rpm) was fitted there
    # (study case 150: 4.8 kHz, gain 0.9 for 2.4, gap 10.4 -> 6.1 after the spall).
    rpm = 3000.0
    base = SimConfig(rpm=rpm, fs_hz=FS, duration_s=2.2, spalled_teeth=(0,), seed=5)
    data = hidden.structural_mode(hidden.simulate_changed(base, spalled_teeth=(0, 10)), FS,
                                  5700.0, 0.023, 2.4)
    rig = RigModel(config=SimConfig(rpm=rpm, fs_hz=FS, spalled_teeth=(0,), seed=1),
                   sources=('test',))
    res = run_model_gap(data, FS, rig, effects=['transfer_path', 'noise_floor',
                                                'extra_spall'])
    assert set(res.found) == {'extra_spall', 'transfer_path'}
    mode = next(s for s in res.steps if s.effect == 'transfer_path')
    assert mode.params['natural_hz'] == pytest.approx(5700.0, rel=0.03)
    assert mode.params['gain'] == pytest.approx(2.4, rel=0.25)
    assert res.gap_final < res.gap_initial / 10.0
