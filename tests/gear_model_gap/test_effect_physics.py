"""The effects' physics as the workflow fits it, against the independent generator.

* an eccentric wheel modulates the mesh timing as well as its load (AM and PM, McFadden
  1986): a hidden PM of 0.1-0.2 rad is fitted with its index, on either shaft, and a
  noise floor is not named for what the modulation spreads;
* the transmission error enters the mesh force linearly, so the workflow's superposition
  of basis simulations equals a direct simulation, and a hidden TE (1x scale and 2x, 3x
  harmonics) is named with its 1x scale;
* a noise floor may not add more power than the record's non-synchronous excess;
* a bearing stiffness or a mesh damping (one parameter, a simulation per trial) is fitted
  to its value, not left near where the search started.

Hidden effects come from tools/model_gap_hidden.py (written from the physical definitions,
not from gear_model_gap.effects).
"""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from gear_model_gap.effects import EffectContext, effect_by_id
from gear_model_gap.features import NonSynchronousExcess, compute_features, feature_spec
from gear_model_gap.rig import RigModel
from gear_model_gap.workflow import _noise_floor_admissible, run_model_gap
from gear_sim_node.model import SimConfig, simulate

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / 'tools'))
import model_gap_hidden as hidden  # noqa: E402

FS = 65536.0


def _rig(rpm: float, spalled: tuple[int, ...] = (), noise: float = 0.0) -> RigModel:
    return RigModel(config=SimConfig(rpm=rpm, fs_hz=FS, noise_std_ms2=noise, seed=1,
                                     spalled_teeth=spalled), sources=('test',))


def _noise_std(rpm: float, spalled: tuple[int, ...], relative: float) -> float:
    """Sensor noise, m/s^2, of ``relative`` times the RMS of the model's own record."""
    return relative * float(np.std(simulate(SimConfig(rpm=rpm, duration_s=0.5,
                                                      spalled_teeth=spalled)).a_py))


@pytest.mark.parametrize(('rpm', 'shaft', 'depth', 'pm', 'phase'), [
    (1500.0, 'pinion', 0.3, 0.18, -0.27), (4500.0, 'pinion', 0.3, 0.10, 1.54),
    (4500.0, 'gear', 0.25, 0.15, 2.2)])
def test_an_eccentric_wheel_is_fitted_with_its_phase_modulation(rpm, shaft, depth, pm, phase):
    clean = simulate(SimConfig(rpm=rpm, fs_hz=FS, duration_s=2.2, seed=4)).a_py
    f_shaft = rpm / 60.0 * (1.0 if shaft == 'pinion' else 16 / 24)
    data = hidden.eccentric_wheel(clean, FS, f_shaft, rpm / 60.0 * 16, depth, phase, pm)
    res = run_model_gap(data, FS, _rig(rpm))
    assert res.found[:1] == ('eccentricity',), res.steps
    step = res.steps[0]
    assert step.variant == shaft
    assert step.params['depth'] == pytest.approx(depth, rel=0.25)
    assert step.params['pm_index_rad'] == pytest.approx(pm, rel=0.5)
    assert 'noise_floor' not in res.found
    assert res.gap_final < res.gap_initial / 3.0


@pytest.mark.parametrize(('rpm', 'spalled'), [(3000.0, (0,)), (1500.0, ())])
def test_the_te_superposition_equals_a_direct_simulation(rpm, spalled):
    from gear_model_gap.workflow import _Applied, _Evaluator

    base = SimConfig(rpm=rpm, fs_hz=FS, duration_s=1.5, seed=2, spalled_teeth=spalled,
                     noise_std_ms2=0.01)
    (te,) = effect_by_id('transmission_error')
    spec = feature_spec(FS, rpm / 60.0, 16, 24)
    measured = compute_features(simulate(base).a_py, spec)
    ctx = EffectContext(fs_hz=FS, pinion_hz=spec.pinion_hz, gear_hz=spec.gear_hz,
                        mesh_hz=spec.mesh_hz, base=base, pm_peak_hz=0.0)
    ev = _Evaluator(measured, ctx, spec, base, None)
    a1 = base.pair.te_amplitude_m
    first = _Applied(te, (0.7, 0.3 * a1, 0.2 * a1))
    ev.signal([first])  # builds the basis, checked against a direct simulation
    assert ev._bases, 'the superposition did not hold against a direct simulation'
    params = (2.6, 0.9 * a1, 0.4 * a1)
    runs = ev.runs
    combined = ev.signal([_Applied(te, params)])
    assert ev.runs == runs  # no new simulation
    direct = simulate(te.apply_config(base, params, None)).a_py
    assert np.std(combined - direct) <= 1e-9 * np.std(direct)


def test_a_hidden_transmission_error_is_named_with_its_scale():
    rpm, spalled = 3000.0, (0,)
    noise = _noise_std(rpm, spalled, 0.01)
    base = SimConfig(rpm=rpm, fs_hz=FS, duration_s=2.2, seed=8, spalled_teeth=spalled,
                     noise_std_ms2=noise)
    a1 = base.pair.te_amplitude_m
    data = hidden.simulate_changed(base, **{'pair.te_amplitude_m': 0.5 * a1,
                                            'extensions.te_harmonics_m': (0.9 * a1,
                                                                          0.4 * a1)})
    res = run_model_gap(data, FS, _rig(rpm, spalled, noise))
    assert res.found[:1] == ('transmission_error',), res.steps
    assert res.steps[0].params['te_scale'] == pytest.approx(0.5, rel=0.3)
    assert res.gap_final < res.gap_initial / 3.0


@pytest.mark.parametrize(('rpm', 'spalled', 'scale', 'h2', 'h3', 'seed'), [
    (1500.0, (), 0.369, 0.747, 0.102, 26), (3000.0, (0,), 2.4, 0.6, 0.15, 9),
    (4500.0, (), 0.45, 0.35, 0.5, 10)])
def test_a_hidden_transmission_error_is_fitted_from_its_mesh_lines(rpm, spalled, scale, h2,
                                                                   h3, seed):
    # A line's power |Z + c D|^2 has a valley between destructive and constructive
    # interference; from the grid of starts alone the fit stayed beside it (study case 26,
    # the first setting: 2x TE 1.49e-6 m fitted at 6e-8 m, gap 2.61 -> 2.24). The starts
    # matched to the record's mesh lines by superposition reach it.
    noise = _noise_std(rpm, spalled, 0.01)
    base = SimConfig(rpm=rpm, fs_hz=FS, duration_s=2.2, seed=seed, spalled_teeth=spalled,
                     noise_std_ms2=noise)
    a1 = base.pair.te_amplitude_m
    data = hidden.simulate_changed(base, **{'pair.te_amplitude_m': scale * a1,
                                            'extensions.te_harmonics_m': (h2 * a1,
                                                                          h3 * a1)})
    res = run_model_gap(data, FS, _rig(rpm, spalled, noise))
    assert res.found == ('transmission_error',), res.steps
    # The 1x scale is not asserted: the features hold line powers, not phases re the shaft,
    # and |Z + s D|^2 = M can have two roots s. At the first setting both are at the noise
    # (0.369: gap 0.68; 0.717, the one fitted: 0.62).
    assert res.steps[0].params['te_2x_m'] == pytest.approx(h2 * a1, rel=0.2)
    assert res.gap_final < res.gap_initial / 3.0


def test_the_line_starts_of_the_te_recover_its_parameters_without_a_simulation():
    from gear_model_gap.workflow import _affine_line_starts, _Evaluator

    rpm = 3000.0
    base = SimConfig(rpm=rpm, fs_hz=FS, duration_s=1.5, seed=2, noise_std_ms2=0.0)
    (te,) = effect_by_id('transmission_error')
    a1 = base.pair.te_amplitude_m
    truth = (1.8, 0.7 * a1, 0.3 * a1)
    spec = feature_spec(FS, rpm / 60.0, 16, 24)
    measured = compute_features(simulate(te.apply_config(base, truth, None)).a_py, spec)
    ctx = EffectContext(fs_hz=FS, pinion_hz=spec.pinion_hz, gear_hz=spec.gear_hz,
                        mesh_hz=spec.mesh_hz, base=base, pm_peak_hz=0.0)
    ev = _Evaluator(measured, ctx, spec, base, None)
    starts = _affine_line_starts(ev, [], te, te.starts(ctx, {}))
    runs = ev.runs
    assert starts and ev.runs == runs  # the basis only, built once
    assert starts[0] == pytest.approx(truth, rel=0.05)
    # With some lines not compared (impulsive content moved them), the others still give it:
    # every line stays in the features' reference, the power of all of them.
    exclude = np.isin(measured.names, ['line_h2', 'line_h5', 'line_h6'])
    ev.compare_only(('line', 'sb'), exclude)
    starts = _affine_line_starts(ev, [], te, te.starts(ctx, {}))
    assert ev.runs == runs
    assert starts[0] == pytest.approx(truth, rel=0.05)


def test_a_te_beside_an_eccentricity_is_fitted_from_the_better_start_family():
    # Study case 139 (4500 rpm, 5 % noise; the record holds impulsive content, so only the
    # line views are compared). The TE's best line start matches the lines better than the
    # grid's (chi^2 4490 against 6684) but fits to a gap of 16.21 against 15.86: taken
    # alone it let a transfer path (15.99) in first, and nothing after it (gap 16.0). Both
    # families' best starts are fitted, and the TE, then the gear eccentricity, are named.
    import model_gap_study as study

    (case,) = [c for c in study.make_cases(120, 40, 30, 20, 2026) if c.index == 139]
    data, model = study.make_record(case, {})
    res = run_model_gap(data, FS, RigModel(config=model, sources=('test',)))
    assert res.found == ('transmission_error', 'eccentricity'), res.steps
    assert res.steps[1].variant == 'gear'
    assert res.gap_final < res.gap_initial / 3.0


def test_a_noise_floor_adding_more_than_the_excess_is_not_admitted():
    (noise,) = effect_by_id('noise_floor')
    (ecc, _) = effect_by_id('eccentricity')
    weak = NonSynchronousExcess('weak', 1e-4, 1e-7, math.nan, 0.0)
    level_ok = math.sqrt(2e-4)  # adds ~2e-4 of the power, within 3x the excess
    assert _noise_floor_admissible(noise, (level_ok, 0.0), weak)
    assert not _noise_floor_admissible(noise, (0.07, 0.0), weak)  # 5e-3: 50x the excess
    assert _noise_floor_admissible(ecc, (0.3, 0.1), weak)  # other effects always pass
    unknown = NonSynchronousExcess('unknown', math.nan, math.nan, math.nan, 0.0)
    assert _noise_floor_admissible(noise, (0.5, 0.0), unknown)  # nothing to check against


@pytest.mark.parametrize(('tooth', 'variant'), [(10, '+6'), (3, '+3')])
def test_an_extra_spall_is_found_at_its_offset_from_the_models_spall(tooth, variant):
    rpm, spalled = 1500.0, (0,)
    noise = _noise_std(rpm, spalled, 0.01)
    base = SimConfig(rpm=rpm, fs_hz=FS, duration_s=2.2, seed=5, spalled_teeth=spalled,
                     noise_std_ms2=noise)
    # Tooth 10 of 16 is 6 teeth from tooth 0 the other way round: the same pattern shifted.
    data = hidden.simulate_changed(base, spalled_teeth=(0, tooth))
    res = run_model_gap(data, FS, _rig(rpm, spalled, noise))
    assert res.found[:1] == ('extra_spall',), res.steps
    assert res.steps[0].variant == variant
    assert res.gap_final < res.gap_initial / 3.0


def test_extra_spall_offsets_beyond_half_the_teeth_are_not_tried():
    from gear_model_gap.workflow import _candidates

    excess = NonSynchronousExcess('none', 0.0, 0.0, math.nan, 0.0)
    spalls = [e.variant for e in _candidates([], None, True, excess, 16)
              if e.id == 'extra_spall']
    assert spalls == ['next'] + [f'+{k}' for k in range(2, 9)]
    healthy = [e.variant for e in _candidates([], None, False, excess, 16)
               if e.id == 'extra_spall']
    assert healthy == ['next']


@pytest.mark.parametrize(('rpm', 'spalled', 'scale'), [
    (1500.0, (), 0.112), (3000.0, (0,), 0.23), (1500.0, (), 0.35)])
def test_a_softer_bearing_is_fitted_to_its_stiffness(rpm, spalled, scale):
    # Two least-squares evaluations from the start 0.2 left the first case at 0.19
    # (gap 59.3 -> 22.8); the grid and Brent search land within 5 %.
    base = SimConfig(rpm=rpm, fs_hz=FS, duration_s=2.2, seed=6, spalled_teeth=spalled)
    data = hidden.simulate_changed(base, bearing_scale=scale)
    res = run_model_gap(data, FS, _rig(rpm, spalled))
    assert res.found[:1] == ('bearing_stiffness',), res.steps
    assert res.steps[0].params['scale'] == pytest.approx(scale, rel=0.05)
    assert res.gap_final < res.gap_initial / 3.0
    assert res.found == ('bearing_stiffness',)


def test_a_hidden_mesh_damping_is_named_alone_with_its_ratio():
    # The two-evaluation fit stopped at a damping ratio that left a gap a transfer path
    # took next (study cases 63 and 95: mesh_damping 2.2, then transfer_path 1.9).
    base = SimConfig(rpm=3000.0, fs_hz=FS, duration_s=2.2, seed=7, noise_std_ms2=0.0)
    data = hidden.simulate_changed(base, **{'pair.mesh_damping_ratio': 0.23})
    res = run_model_gap(data, FS, _rig(3000.0))
    assert res.found == ('mesh_damping',), res.steps
    assert res.steps[0].params['damping_ratio'] == pytest.approx(0.23, rel=0.05)


def test_the_warp_reader_is_exact_far_below_what_a_wheel_puts_between_the_lines():
    # Tones read at an eccentric wheel's warped times (4500 rpm, index 0.3 rad) against the
    # exact tones at those times, inside the record: below -90 dB re the tone up to 18 kHz,
    # where a gear record's content is, and 25 dB or more under the x2 polyphase reader
    # with a cubic spline used before at every frequency up to 0.44 fs (-59 to -23 dB: its
    # error was 30 dB above what a wheel puts at pinion orders 2 and 3 of a noise-free
    # record's envelope).
    from gear_model_gap.effects import warped_reader
    from gear_model_gap.features import band_limited_reader

    t = np.arange(int(2.2 * FS)) / FS
    tau = t + 0.3 * np.sin(2 * np.pi * 75.0 * t) / (2 * np.pi * 1200.0)
    inside = slice(2000, -2000)
    for f_hz in (400.0, 3_700.0, 12_100.0, 18_000.0, 24_300.0, 29_000.0):
        x, exact = np.sin(2 * np.pi * f_hz * t + 0.4), np.sin(2 * np.pi * f_hz * tau + 0.4)

        def error_db(read, x=x, exact=exact) -> float:
            y = read(tau * FS)
            return 20 * np.log10(np.std((y - exact)[inside]) / np.std(exact[inside]))

        new, old = error_db(warped_reader(x)), error_db(band_limited_reader(x, 2))
        assert new < old - 25.0, (f_hz, new, old)
        if f_hz <= 18_000.0:
            assert new < -90.0, (f_hz, new)


def test_a_speed_fluctuation_reads_the_record_at_the_angle_and_scales_it_by_the_speed():
    # Tones fixed to the shaft angle read at omega_0 (1 + eps cos(2 pi f_v t + phi)): each
    # comes out at the angle the fluctuating shaft reaches, theta = omega_0 (t + eps
    # (sin(2 pi f_v t + phi) - sin phi) / (2 pi f_v)), with its amplitude times the speed
    # ratio to the power n (n = 2: the acceleration of a pattern fixed to the angle; n = 0:
    # none).
    (speed,) = effect_by_id('speed_fluctuation')
    rpm, f_v, eps = 1500.0, 3.3, 0.02
    ctx = EffectContext(fs_hz=FS, pinion_hz=rpm / 60.0, gear_hz=rpm / 90.0,
                        mesh_hz=16 * rpm / 60.0, base=SimConfig(rpm=rpm), pm_peak_hz=f_v)
    t = np.arange(int(2.2 * FS)) / FS
    inside = slice(2000, -2000)
    for phi in (0.0, 2.4):
        arg = 2 * np.pi * f_v * t + phi
        angle_s = t + eps * (np.sin(arg) - np.sin(phi)) / (2 * np.pi * f_v)
        ratio = 1.0 + eps * np.cos(arg)
        for f_hz in (400.0, 4_800.0):
            for n in (0.0, 2.0, -1.5):
                y = speed.apply_signal(np.cos(2 * np.pi * f_hz * t), (f_v, eps, n, phi), ctx)
                exact = np.cos(2 * np.pi * f_hz * angle_s) * ratio ** n
                assert np.max(np.abs(y - exact)[inside]) < 1e-5, (phi, f_hz, n)


@pytest.mark.parametrize(('rpm', 'spalled', 'f_v', 'depth', 'phase', 'gain'), [
    (1500.0, (0,), 4.79, 0.015, 2.57, 1.0), (3000.0, (), 3.78, 0.0264, 2.87, 1e3),
    (3000.0, (), 3.78, 0.0264, 2.87, 1.0), (3000.0, (), 3.78, 0.0264, -1.1, 1.0),
    (4500.0, (), 2.2, 0.012, 0.53, 1.0)])
def test_a_hidden_speed_fluctuation_is_named_alone_with_its_depth_and_exponent(
        rpm, spalled, f_v, depth, phase, gain):
    # The independent generator's speed fluctuation: warped time and amplitude ~ speed^2.
    # From the line's index (read 2-3x low when beta_1 is 2 rad and more) the old four
    # starts left the depth in a wrong valley and an eccentricity filled the rest (study
    # cases 116 and 44: gaps 11.4 and 6.9 after the speed step); without the amplitude
    # term a noise-free record kept a transfer path (case 28); fitted at phase 0, a record
    # whose speed had the phase 2.87 rad kept a gap of 5.4 and named an eccentricity.
    clean = simulate(SimConfig(rpm=rpm, fs_hz=FS, duration_s=2.2, seed=4,
                               spalled_teeth=spalled)).a_py
    data = gain * hidden.speed_variation(clean, FS, f_v, depth, phase)
    res = run_model_gap(data, FS, _rig(rpm, spalled))
    assert res.found == ('speed_fluctuation',), res.steps
    p = res.steps[0].params
    assert p['frequency_hz'] == pytest.approx(f_v, abs=0.05)
    assert p['depth'] == pytest.approx(depth, rel=0.15)
    assert p['speed_exponent'] == pytest.approx(2.0, abs=0.7)
    assert res.gap_final < res.gap_initial / 3.0


@pytest.mark.parametrize(('rpm', 'spalled', 'f_v', 'depth', 'phase', 'noise'), [
    (1500.0, (), 0.502, 0.00423, -0.499, 0.01), (1500.0, (), 0.679, 0.0083, 2.06, 0.0),
    (3000.0, (0,), 0.9, 0.006, -2.2, 0.01)])
def test_a_speed_fluctuation_of_few_cycles_is_fitted_at_its_frequency(rpm, spalled, f_v,
                                                                     depth, phase, noise):
    # Study cases 108 and 52 (the first two): about one cycle in the record; from the Hann
    # peak (1.63 Hz) the fit closed the gap 2.76 -> 1.24 and 7.07 -> 3.16 only.
    noise_std = _noise_std(rpm, spalled, noise)
    base = SimConfig(rpm=rpm, fs_hz=FS, duration_s=2.2, seed=5, spalled_teeth=spalled,
                     noise_std_ms2=noise_std)
    data = hidden.speed_variation(simulate(base).a_py, FS, f_v, depth, phase)
    res = run_model_gap(data, FS, _rig(rpm, spalled, noise_std))
    assert res.found == ('speed_fluctuation',), res.steps
    p = res.steps[0].params
    assert p['frequency_hz'] == pytest.approx(f_v, abs=0.03)
    assert p['depth'] == pytest.approx(depth, rel=0.15)
    assert res.gap_final < res.gap_initial / 3.0


def test_a_transfer_path_and_a_mesh_damping_are_backfitted_in_turn():
    # Study case 149: the mesh damping (a simulation per trial) was fitted once beside the
    # transfer path fitted before it (2332 Hz, zeta 0.12 for 2051 Hz, 0.08); refitting the
    # path alone left the gap at 7.3 of 21.5. Backfitted in rounds, both land.
    rpm, spalled = 3000.0, (0,)
    noise = _noise_std(rpm, spalled, 0.05)
    base = SimConfig(rpm=rpm, fs_hz=FS, duration_s=2.2, seed=149, spalled_teeth=spalled,
                     noise_std_ms2=noise)
    data = hidden.structural_mode(
        hidden.simulate_changed(base, **{'pair.mesh_damping_ratio': 0.0235}), FS, 2051.0,
        0.08, 9.76)
    res = run_model_gap(data, FS, _rig(rpm, spalled, noise))
    assert sorted(res.found) == ['mesh_damping', 'transfer_path'], res.steps
    params = {s.effect: s.params for s in res.steps}
    assert params['mesh_damping']['damping_ratio'] == pytest.approx(0.0235, rel=0.1)
    assert params['transfer_path']['natural_hz'] == pytest.approx(2051.0, rel=0.03)
    assert res.gap_final < res.gap_initial / 3.0


@pytest.mark.parametrize(('rpm', 'scale', 'f_v', 'depth', 'phase'), [
    (1500.0, 0.11, 4.43, 0.0046, 1.54), (1500.0, 0.23, 1.31, 0.0268, -0.29),
    (3000.0, 0.128, 7.97, 0.0188, 1.42)])
def test_a_bearing_fitted_before_a_speed_fluctuation_is_refitted_with_it(rpm, scale, f_v,
                                                                          depth, phase):
    # A softer bearing and a speed fluctuation, both hidden. Whichever is fitted first takes
    # part of the other's signature; the bearing (a simulation per trial) was left as first
    # fitted, and a transfer path took what that left (study cases 128 and 129: bearing
    # 0.057 for 0.11, gap 12.1 with a spurious transfer path), or, where the speed went
    # first from the wide grid of depths although two harmonics read its index alike, it
    # was fitted at 9 % and an eccentricity and a mesh damping were named (case 155).
    base = SimConfig(rpm=rpm, fs_hz=FS, duration_s=2.2, seed=8)
    data = hidden.speed_variation(hidden.simulate_changed(base, bearing_scale=scale), FS,
                                  f_v, depth, phase)
    res = run_model_gap(data, FS, _rig(rpm))
    assert sorted(res.found) == ['bearing_stiffness', 'speed_fluctuation'], res.steps
    params = {s.effect: s.params for s in res.steps}
    # At 1.31 Hz the record holds under 3 cycles of the speed: from the Hann line's
    # frequency alone the amplitude exponent was barely determined (4 +- 2) and the bearing
    # took what it left (0.18 for 0.23); from the line's least-squares sinusoid, 0.230.
    assert params['bearing_stiffness']['scale'] == pytest.approx(scale, rel=0.1)
    assert params['speed_fluctuation']['depth'] == pytest.approx(depth, rel=0.15)
    assert res.gap_final < res.gap_initial / 3.0
