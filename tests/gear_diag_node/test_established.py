import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gear_diag_node.dsp.bearing import bearing_orders, parse_bearing
from gear_diag_node.dsp.config import DiagnosisConfig
from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.established import ChainParams, established_chain, refine_speeds
from gear_diag_node.dsp.families import DEFAULT_FAMILIES, speeds_from_rpm
from gear_diag_node.dsp.pipeline import diagnose
from gear_diag_node.parameters import config_from_parameter_file, default_config_path

sys.path.insert(0, str(Path(__file__).parent))
from bearing_signals import bearing_signal  # noqa: E402
from gear_signals import gear_signal  # noqa: E402

ORDERS = bearing_orders(parse_bearing('n=8,d=0.235,D=1.245,angle=0'))
FAMILIES = DEFAULT_FAMILIES + ORDERS.families()
FS_B = 48828.0


@pytest.mark.parametrize('band', ['full', 'kurtogram'])
def test_an_outer_race_fault_under_strong_gear_lines_is_found_by_the_bearing_branch(band):
    x = bearing_signal(order=ORDERS.bpfo, slip=-0.011, shaft_harmonics=5.0, seed=3)
    r = established_chain(x, FS_B, speeds_from_rpm(1500.0), FAMILIES,
                          ChainParams(bearing_band=band))
    assert r.best is not None and r.best.family.name == 'BPFO'
    assert r.branch_of['BPFO'] == 'bearing' and r.branch_of['pinion'] == 'gear'
    assert r.best.fundamental_hz == pytest.approx(ORDERS.bpfo * 25.0 * 0.989, rel=0.003)


def test_an_inner_race_fault_is_not_taken_for_a_pinion_tooth_fault():
    # The load zone modulates the strikes at the shaft rate: shaft lines in every envelope.
    x = bearing_signal(order=ORDERS.bpfi, slip=0.01, load_modulation=1.0, impulse=2.0, seed=5)
    r = established_chain(x, FS_B, speeds_from_rpm(1500.0), FAMILIES)
    assert r.best.family.name == 'BPFI'
    assert r.candidates[0].family.name == 'BPFI'


def test_no_bearing_fault_gives_no_verdict():
    for seed in range(3):
        x = bearing_signal(order=ORDERS.bpfo, impulse=0.0, seed=seed)
        assert established_chain(x, FS_B, speeds_from_rpm(1500.0), FAMILIES).best is None


def test_a_double_spall_gives_the_pinion_and_h_through_the_gear_branch():
    x = gear_signal(spalled=(3, 5), noise_std=0.3, seed=2)
    d = diagnose(x, DiagnosisConfig(fs_hz=65536.0, rpm=1500.0, chain='established'))
    assert (d.fault_family, d.fault_kind, d.h_estimate) == ('pinion', 'double_tooth', 1)
    assert d.chain == 'established' and d.candidates[0]['family'] == 'pinion'
    assert d.method == 'established-gear'


def test_the_progress_callback_reports_every_step():
    steps = []
    x = bearing_signal(order=ORDERS.bpfo, seed=0)
    established_chain(x, FS_B, speeds_from_rpm(1500.0), FAMILIES,
                      progress=lambda step, frac: steps.append((step, frac)))
    assert steps[-1] == ('done', 1.0)
    assert [f for _, f in steps] == sorted(f for _, f in steps)


@pytest.mark.parametrize('error', [-0.005, -0.002, 0.003, 0.005])
def test_a_given_speed_off_by_half_a_percent_is_refined_on_the_mesh(error):
    x = gear_signal(spalled=(3, 5), noise_std=0.3, seed=2)
    s, refined = refine_speeds(x, 65536.0, speeds_from_rpm(1500.0 * (1 + error)), 0.005)
    assert refined
    assert s.pinion_hz == pytest.approx(25.0, rel=2e-4)


def test_a_machine_without_that_mesh_keeps_the_given_speed():
    x = np.random.default_rng(0).standard_normal(48828)
    s, refined = refine_speeds(x, FS_B, speeds_from_rpm(1500.0), 0.005)
    assert not refined and s.pinion_hz == 25.0


@pytest.mark.parametrize('kw,match', [
    ({'chain': 'fast'}, "chain='fast' must be one of"),
    ({'bearing_band': 'narrow'}, "bearing_band='narrow' must be one of"),
    ({'ses_harmonics': 0}, r'ses_harmonics=0 must be an integer in 1..50'),
    ({'slip_tol': 0.5}, r'slip_tol=0.5 must be a relative tolerance in \[0, 0.1\)'),
    ({'speed_tol': -1.0}, r'speed_tol=-1.0 must be a relative tolerance'),
    ({'p_false': 1.0}, r'p_false=1.0 must be a false-alarm probability in \(0, 1\)'),
    ({'bearings': ('n=8,d=0.235',)}, 'lacks D'),
])
def test_bad_established_settings_are_refused_naming_them(kw, match):
    with pytest.raises(DiagnosisError, match=match):
        DiagnosisConfig(fs_hz=48828.0, **kw)


def test_established_chain_refuses_an_unknown_band_and_no_family():
    x = bearing_signal(order=ORDERS.bpfo, seed=0)
    with pytest.raises(DiagnosisError, match="bearing_band='x' must be one of"):
        established_chain(x, FS_B, speeds_from_rpm(1500.0), FAMILIES,
                          ChainParams(bearing_band='x'))  # type: ignore[arg-type]
    with pytest.raises(DiagnosisError, match='at least one FaultFamily'):
        established_chain(x, FS_B, speeds_from_rpm(1500.0), [])


def test_a_bearing_geometry_is_expanded_once_and_survives_replace():
    cfg = DiagnosisConfig(fs_hz=48828.0, bearings=('n=8,d=0.235,D=1.245,angle=0',
                                                   'n=9,d=7.94,D=39.04'))
    names = [f.name for f in cfg.families]
    assert names == ['pinion', 'gear', 'BPFO', 'BPFI', 'BSF', 'FTF',
                     'B2_BPFO', 'B2_BPFI', 'B2_BSF', 'B2_FTF']
    assert [f.name for f in cfg.replace(rpm=1500.0).families] == names


def test_every_1s_window_of_the_40s_h1_synthesis_is_diagnosed_h1__needs_simulator_steady_state_fix(
        tmp_path):
    """Issue 14 regression: 1-s windows of `gear-sim synth --rpm 1500 --spalled-teeth 0,2
    --duration 40` all give pinion 25 Hz, H = 1 with the shipped configuration (before the
    simulator's steady-state fix, windows from 6.5 s on differed by 2 % near 11.8 kHz and
    the paper chain reported them healthy)."""
    out = tmp_path / 'run'
    gear_sim = Path(sys.executable).parent / 'gear-sim'
    subprocess.run([str(gear_sim), 'synth', '--out', str(out), '--rpm', '1500',
                    '--spalled-teeth', '0,2', '--duration', '40', '--format', 'npy'],
                   check=True, capture_output=True)
    x = np.load(out / 'a_py.npy')
    fs = 65536.0
    cfg = config_from_parameter_file(default_config_path(), fs_hz=fs, rpm=1500.0)
    wrong = []
    for i in range(40):
        d = diagnose(x[int(i * fs):int((i + 1) * fs)], cfg)
        got = (d.fault_family, d.fault_kind, d.h_estimate)
        if got != ('pinion', 'double_tooth', 1) or abs(d.fault_frequency_hz - 25.0) > 0.25:
            wrong.append((i, got))
    assert not wrong


def test_a_machine_without_gears_may_configure_bearings_only():
    cfg = DiagnosisConfig(fs_hz=48828.0, families=(), bearings=('n=8,d=0.235,D=1.245',))
    assert [f.name for f in cfg.families] == ['BPFO', 'BPFI', 'BSF', 'FTF']
    with pytest.raises(DiagnosisError, match=r'a non-empty list of families \(or bearings\)'):
        DiagnosisConfig(fs_hz=48828.0, families=())
