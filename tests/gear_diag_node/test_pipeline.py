import json
import sys
from pathlib import Path

import numpy as np
import pytest

from gear_diag_node.dsp.config import DiagnosisConfig
from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.pipeline import diagnose
from gear_diag_node.dsp.vmd import VMDWarmStart

sys.path.insert(0, str(Path(__file__).parent))
from gear_signals import gear_signal

FS = 65536.0
CONTRACT_KEYS = {'fault_detected', 'fault_frequency_hz', 'fault_family', 'faulty_shaft',
                 'h_estimate', 'h_confidence', 'impulse_interval_s', 'band_center_hz',
                 'band_width_hz', 'band_kurtosis', 'kurtosis', 'rms', 'sa', 'crest_factor',
                 'shaft_hz', 'mesh_hz', 'method', 'processing_time_s'}


def cfg(**kw):
    kw.setdefault('fs_hz', FS)
    kw.setdefault('rpm', 1500.0)
    kw.setdefault('method', 'fk')
    return DiagnosisConfig(**kw)


@pytest.mark.parametrize(('spalled', 'kind', 'h'), [
    ((3,), 'single_tooth', None),
    ((3, 4), 'double_tooth', 0),
    ((3, 5), 'double_tooth', 1),
    ((3, 6), 'double_tooth', 2),
])
@pytest.mark.parametrize('rpm', [1500.0, 4500.0])
def test_spalled_pinion_is_found_at_the_shaft_rate_with_h(spalled, kind, h, rpm):
    x = gear_signal(spalled=spalled, rpm=rpm, noise_std=0.3, seed=11)
    d = diagnose(x, cfg(rpm=rpm))
    assert d.fault_detected
    assert d.fault_family == 'pinion' and d.faulty_shaft == 'pinion'
    # the fault frequency is the pinion rate (25 Hz at 1500 rpm), not the 400 Hz mesh
    assert d.fault_frequency_hz == pytest.approx(rpm / 60.0, rel=0.005)
    assert d.mesh_hz == pytest.approx(16 * rpm / 60.0)
    assert d.fault_kind == kind
    assert d.h_estimate == h
    if h is not None:
        t_m = 60.0 / rpm / 16
        # overlapping ring-downs shift the peaks a little; H rounds within t_m / 2
        assert abs(d.impulse_interval_s - (h + 1) * t_m) < 0.25 * t_m
        assert d.h_confidence > 0.3


@pytest.mark.parametrize('seed', [0, 1, 2])
@pytest.mark.parametrize('am_depth', [0.0, 0.5])
def test_healthy_gear_is_not_flagged_even_with_shaft_rate_modulation(seed, am_depth):
    x = gear_signal(spalled=(), am_depth=am_depth, noise_std=0.3, seed=seed)
    for method in ('fk', 'vmd-fk'):
        d = diagnose(x, cfg(method=method))
        assert not d.fault_detected, d.notes
        assert d.fault_kind == 'healthy'
        assert d.fault_frequency_hz is None and d.h_estimate is None


def test_gear_wheel_fault_names_the_gear():
    x = gear_signal(spalled=(2, 4), gear_fault_teeth=24, noise_std=0.3, seed=4)
    d = diagnose(x, cfg())
    assert d.fault_detected and d.fault_family == 'gear' and d.faulty_shaft == 'gear'
    assert d.fault_frequency_hz == pytest.approx(50.0 / 3.0, rel=0.01)
    assert d.fault_kind == 'double_tooth' and d.h_estimate == 1


def test_speed_is_estimated_from_the_mesh_when_not_given():
    x = gear_signal(spalled=(3, 4), rpm=3000.0, noise_std=0.3, seed=5)
    d = diagnose(x, cfg(rpm=None))
    assert d.speed_source == 'mesh'
    assert d.shaft_hz == pytest.approx(50.0, rel=1e-3)
    assert d.fault_detected and d.h_estimate == 0
    assert any('estimated from the mesh' in n for n in d.notes)


def test_vmd_fk_selects_imfs_and_hands_over_its_warm_start():
    x = gear_signal(spalled=(3, 5), noise_std=0.3, seed=6, duration_s=1.25)
    hop = 16384
    c = cfg(method='vmd-fk')
    d1 = diagnose(x[:65536], c, next_hop_samples=hop)
    assert d1.method == 'vmd-fk' and len(d1.imf_correlations) == 7
    assert d1.selected_imfs and all(d1.imf_correlations[i] > 0.6 for i in d1.selected_imfs)
    assert d1.fault_detected and d1.h_estimate == 1
    ws = d1.vmd_warm_start
    assert isinstance(ws, VMDWarmStart) and ws.hop == hop and ws.modes.shape == (7, 65536)
    d2 = diagnose(x[hop:hop + 65536], c, warm_start=ws)
    assert d2.fault_detected and d2.h_estimate == 1
    assert d2.vmd_warm_start.modes is None  # no hop given: centre frequencies only
    assert 'vmd_warm_start' not in d2.to_dict() and 'modes' not in d2.to_dict()


def test_arrays_for_plots_are_computed_when_read_and_equal_the_direct_computation():
    # The chain itself needs neither the K time-domain IMFs nor the raw window's TSA: the
    # diagnosis computes them on first access, and they must be what they were computed as.
    from gear_diag_node.dsp.stats import time_synchronous_average

    x = gear_signal(spalled=(3, 5), noise_std=0.3, seed=6, duration_s=1.0)
    d = diagnose(x, cfg(method='vmd-fk'))
    assert 'modes' not in vars(d.mode_source) and 'tsa' not in vars(d)
    modes = d.modes
    assert modes.shape == (7, x.size) and d.modes is modes
    np.testing.assert_allclose(d.reconstructed, modes[list(d.selected_imfs)].sum(axis=0),
                               rtol=0, atol=1e-12 * np.abs(modes).max())
    np.testing.assert_array_equal(d.tsa, time_synchronous_average(x, FS, d.shaft_hz)[0])
    short = diagnose(x[:2000], cfg(fs_hz=8192.0, rpm=60.0, mesh_residual=False))  # 1 rev: 8192
    assert short.tsa is None
    assert any('no time-synchronous average' in n for n in short.notes)


def test_tracking_vmd_budget_applies_to_warm_started_windows_only():
    x = gear_signal(spalled=(3, 5), noise_std=0.3, seed=6, duration_s=1.25)
    hop = 16384
    c = cfg(method='vmd-fk', vmd_tol=1e-30, vmd_max_iter=120, vmd_warm_max_iter=15,
            vmd_solver='admm')
    cold = diagnose(x[hop:hop + 65536], c)  # offline: no warm start, the full budget
    assert cold.vmd_n_iter == 120
    d1 = diagnose(x[:65536], c, next_hop_samples=hop)
    warm = diagnose(x[hop:hop + 65536], c, warm_start=d1.vmd_warm_start)
    assert warm.vmd_n_iter == 15
    assert warm.fault_detected and warm.h_estimate == 1 == cold.h_estimate
    assert warm.fault_frequency_hz == pytest.approx(cold.fault_frequency_hz, abs=0.05)
    # the relative stop is scale-invariant: the same sweeps for the signal in any unit
    rel = c.replace(vmd_warm_rel_tol=1e-4)
    n_iter = []
    for scale in (1.0, 1e3):
        d = diagnose(scale * x[:65536], rel, next_hop_samples=hop)
        n_iter.append(diagnose(scale * x[hop:hop + 65536], rel,
                               warm_start=d.vmd_warm_start).vmd_n_iter)
    assert n_iter[0] == n_iter[1] < 15


def _verdict(d):
    return (d.fault_detected, d.fault_kind, d.fault_family, d.faulty_shaft, d.h_estimate,
            d.selected_imfs, d.band_center_hz, d.band_width_hz)


@pytest.mark.parametrize(('spalled', 'rpm', 'seed', 'gain'), [
    ((), 1500.0, 0, 1.0),
    ((3,), 1500.0, 1, 1.0),
    ((3, 5), 1500.0, 2, 1e3),
    ((3, 4), 4500.0, 3, 1e-2),
    ((3, 6), 3000.0, 4, 1.0),
])
def test_cold_vmd_by_anderson_gives_the_diagnosis_of_the_admm_sweeps(spalled, rpm, seed, gain):
    x = gain * gear_signal(spalled=spalled, rpm=rpm, noise_std=0.3, seed=seed)
    c = cfg(method='vmd-fk', rpm=rpm, vmd_tol=1e-7 * gain**2)
    fast = diagnose(x, c.replace(vmd_solver='anderson'))
    ref = diagnose(x, c.replace(vmd_solver='admm'))
    assert _verdict(fast) == _verdict(ref)
    if ref.fault_detected:
        assert fast.fault_frequency_hz == pytest.approx(ref.fault_frequency_hz, rel=1e-6)
    assert fast.vmd_converged and fast.vmd_n_iter < ref.vmd_n_iter
    if ref.vmd_converged:
        # where the sweeps converge they are on the way to the fixed point anderson returns
        np.testing.assert_allclose(fast.modes_center_hz, ref.modes_center_hz, rtol=1e-3)


def test_the_shipped_default_solves_cold_windows_by_anderson_and_warm_ones_by_sweeps():
    assert DiagnosisConfig(fs_hz=FS).vmd_solver == 'anderson'
    x = gear_signal(spalled=(3, 5), noise_std=0.3, seed=6, duration_s=1.25)
    hop = 16384
    c = cfg(method='vmd-fk', vmd_warm_max_iter=15, vmd_tol=1e-30)
    d1 = diagnose(x[:65536], c, next_hop_samples=hop)
    # anderson: ANDERSON_FIRST_SWEEPS + 1 ADMM sweeps, whatever vmd_tol asks of the sweeps
    assert d1.vmd_n_iter == 11
    warm = diagnose(x[hop:hop + 65536], c, warm_start=d1.vmd_warm_start)
    assert warm.vmd_n_iter == 15
    assert d1.h_estimate == warm.h_estimate == 1


def test_emd_fk_baseline_runs_the_same_chain_and_its_imfs_carry_the_impulses():
    x = gear_signal(spalled=(3, 4), noise_std=0.3, seed=7)
    d = diagnose(x, cfg(method='emd-fk', emd_max_imf=5))
    assert d.method == 'emd-fk' and 1 <= len(d.imf_correlations) <= 5
    assert all(d.imf_correlations[i] > 0.6 for i in d.selected_imfs) or d.selection_fallback
    # The 0.6 rule keeps the mesh-dominated IMF; with every IMF kept the impulses are found.
    d_all = diagnose(x, cfg(method='emd-fk', emd_max_imf=5, corr_threshold=-0.99))
    assert d_all.fault_detected and d_all.fault_family == 'pinion' and d_all.h_estimate == 0


def test_runner_up_band_is_used_when_another_impulsive_source_holds_the_maximum():
    x = gear_signal(spalled=(3, 4), noise_std=0.3, seed=8)
    # An impulsive source at 20 kHz every 4096 samples (16 Hz), unrelated to either shaft.
    tt = np.arange(300) / FS
    burst = 6.0 * np.hanning(300) * np.sin(2 * np.pi * 20000.0 * tt)
    for i in range(100, x.size - 300, 4096):
        x[i:i + 300] += burst
    paper = diagnose(x, cfg())
    assert paper.band_center_hz > 15000.0 and not paper.fault_detected
    wider = diagnose(x, cfg(fk_candidates=3))
    assert wider.fault_detected and wider.h_estimate == 0
    assert wider.band_center_hz < 15000.0
    assert any('candidate band' in n for n in wider.notes)


def test_to_dict_is_json_with_the_contract_keys():
    d = diagnose(gear_signal(spalled=(3,), noise_std=0.3), cfg())
    out = json.loads(json.dumps(d.to_dict()))
    assert CONTRACT_KEYS <= set(out)
    assert out['method'] == 'fk' and out['h_estimate'] is None
    assert out['processing_time_s'] > 0


def test_a_flat_yaml_mapping_configures_the_library_with_null_for_automatic(tmp_path):
    path = tmp_path / 'diag.yaml'
    path.write_text('rpm: null\nfk_nlevel: 4\nmethod: fk\nwindow_s: 2.0\n'
                    "families: ['pinion=1@pinion', 'BPFO=3.57']\n")
    c = DiagnosisConfig.from_yaml(path, fs_hz=FS)
    assert c.rpm is None and c.fk_nlevel == 4 and c.method == 'fk'
    assert [f.name for f in c.families] == ['pinion', 'BPFO']
    c2 = c.replace(families=(*c.families, 'BPFI=5.43'))
    assert c2.families[-1].order == 5.43


def test_the_library_does_not_read_minus_one_as_automatic():
    # -1 for None is a ROS convention (gear_diag_node.parameters), not the library's.
    with pytest.raises(DiagnosisError, match='rpm=-1.0 must be None or a positive'):
        DiagnosisConfig.from_mapping({'rpm': -1.0}, fs_hz=FS)


@pytest.mark.parametrize(('text', 'match'), [
    ('- 1\n- 2\n', 'expected a YAML mapping'),
    ('rpm: [\n', 'cannot read the diagnosis configuration'),
    ('rpm: 1500\n', 'fs_hz is required'),
])
def test_an_unusable_yaml_file_is_refused_naming_the_problem(tmp_path, text, match):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(DiagnosisError, match=match):
        DiagnosisConfig.from_yaml(path)


@pytest.mark.parametrize(('kw', 'match'), [
    ({'fs_hz': 0.0}, 'fs_hz=0.0 must be a positive'),
    ({'rpm': -5.0}, 'rpm=-5.0 must be None or a positive'),
    ({'method': 'wavelet'}, "method='wavelet' must be one of"),
    ({'teeth_pinion': 2}, 'teeth_pinion=2 must be an integer tooth count'),
    ({'corr_threshold': 1.0}, r'corr_threshold=1.0 must be in \(-1, 1\)'),
    ({'families': ('a=1', 'a=2')}, 'distinct names'),
    ({'min_harmonics': 9}, 'min_harmonics=9 must be an integer in 1..n_harmonics=5'),
    ({'vmd_warm_max_iter': -1}, r'vmd_warm_max_iter=-1 must be an integer >= 0'),
    ({'vmd_warm_modes': 'zero'}, "vmd_warm_modes='zero' must be 'shifted' or 'fixed_point'"),
    ({'vmd_warm_rel_tol': 1.5}, r'vmd_warm_rel_tol=1.5 must be in \[0, 1\)'),
    ({'vmd_solver': 'lbfgs'}, "vmd_solver='lbfgs' must be 'anderson' or 'admm'"),
    ({'vmd_tau': 1.0}, "vmd_solver='anderson' must be 'admm' when vmd_tau=1.0 is not 0"),
])
def test_bad_configuration_is_refused_naming_the_field(kw, match):
    with pytest.raises(DiagnosisError, match=match):
        cfg(**kw)


def test_bad_signals_are_refused_naming_the_problem():
    c = cfg()
    with pytest.raises(DiagnosisError, match='1-D'):
        diagnose(np.zeros((2, 1000)), c)
    with pytest.raises(DiagnosisError, match='100 samples, need at least 256'):
        diagnose(np.ones(100), c)
    x = np.random.default_rng(0).standard_normal(4096)
    x[10] = np.inf
    with pytest.raises(DiagnosisError, match='1 non-finite samples'):
        diagnose(x, c)
    with pytest.raises(DiagnosisError, match='constant'):
        diagnose(np.ones(4096), c)
    with pytest.raises(DiagnosisError, match=r'signal peak 1.17e\+254 is out of range'):
        diagnose(np.r_[np.zeros(4095), 1.17e254], c)


def test_a_window_at_the_sample_limit_gives_finite_statistics_and_no_warning():
    import warnings

    from gear_diag_node.dsp.pipeline import MAX_ABS_SAMPLE

    x = gear_signal(spalled=(3, 5), noise_std=0.3, seed=6)
    x *= MAX_ABS_SAMPLE / np.max(np.abs(x))
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        d = diagnose(x, cfg(method='vmd-fk'))
    assert np.isfinite([d.rms, d.kurtosis, d.sa, d.crest_factor]).all()
    assert d.fault_detected and d.h_estimate == 1  # the verdict does not depend on the unit


@pytest.fixture(scope='module')
def simulated_h1():
    """1 s of the model, spalls on teeth 0 and 2 (H = 1), 1500 rpm, 1.5 m/s^2 sensor noise."""
    from gear_sim_node.model import SimConfig, simulate

    cfg = SimConfig(rpm=1500.0, spalled_teeth=(0, 2), duration_s=1.0, noise_std_ms2=1.5, seed=3)
    return simulate(cfg).a_py


def test_mesh_residual_lets_the_paper_chain_find_h_on_the_model(simulated_h1):
    cfg = DiagnosisConfig(fs_hz=65536.0, rpm=1500.0)
    d = diagnose(simulated_h1, cfg)
    assert d.fault_detected and d.faulty_shaft == 'pinion' and d.h_estimate == 1
    assert d.fault_frequency_hz == pytest.approx(25.0, rel=0.01)
    # Without it the kurtogram takes the mesh impulses every tooth makes and sees no fault.
    raw = diagnose(simulated_h1, cfg.replace(mesh_residual=False, fk_max_frequency_hz=32768.0))
    assert not raw.fault_detected
    # Statistics stay those of the raw window (Eqs. 15-17).
    assert d.kurtosis == pytest.approx(raw.kurtosis) and d.rms == pytest.approx(raw.rms)


def test_kurtogram_bands_stay_inside_the_analysis_span(simulated_h1):
    d = diagnose(simulated_h1, DiagnosisConfig(fs_hz=65536.0, rpm=1500.0, method='fk'))
    assert d.band_center_hz + d.band_width_hz / 2 <= 65536.0 / 2.56 + 1e-6
    wide = diagnose(simulated_h1, DiagnosisConfig(fs_hz=65536.0, rpm=1500.0, method='fk',
                                                  fk_max_frequency_hz=5000.0))
    assert wide.band_center_hz + wide.band_width_hz / 2 <= 5000.0
