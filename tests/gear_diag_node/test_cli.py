import io
import json
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.io import wavfile

from gear_diag_node.cli import analyze, build_parser, main

sys.path.insert(0, str(Path(__file__).parent))
from gear_signals import gear_signal

FS = 65536


def run(argv):
    out, err = io.StringIO(), io.StringIO()
    code = analyze(build_parser().parse_args(argv), stdout=out, stderr=err)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope='module')
def h1_npy(tmp_path_factory):
    path = tmp_path_factory.mktemp('cli') / 'h1.npy'
    np.save(path, gear_signal(spalled=(3, 5), noise_std=0.3, seed=2))
    return path


def test_json_has_the_documented_keys_and_the_right_answer(h1_npy):
    code, out, err = run(['analyze', str(h1_npy), '--fs', str(FS), '--rpm', '1500',
                          '--method', 'fk', '--json'])
    assert code == 0, err
    d = json.loads(out)
    for key in ('fault_detected', 'fault_frequency_hz', 'fault_family', 'faulty_shaft',
                'h_estimate', 'impulse_interval_s', 'band_center_hz', 'band_width_hz',
                'kurtosis', 'rms', 'sa', 'shaft_hz', 'mesh_hz', 'method'):
        assert key in d
    assert d['fault_detected'] and d['fault_family'] == 'pinion' and d['h_estimate'] == 1
    assert d['fault_frequency_hz'] == pytest.approx(25.0, abs=0.1)
    assert d['method'] == 'fk' and d['speed_source'] == 'rpm'


def test_plots_are_written_and_text_report_names_the_fault(h1_npy, tmp_path):
    code, out, _ = run(['analyze', str(h1_npy), '--fs', str(FS), '--rpm', '1500',
                        '--chain', 'paper', '--plot', str(tmp_path)])
    assert code == 0
    assert 'double_tooth on the pinion' in out and 'H                1' in out
    names = {p.name for p in tmp_path.glob('*.png')}
    assert {'vmd_modes.png', 'imf_correlations.png', 'kurtogram.png', 'filtered_signal.png',
            'envelope_spectrum.png', 'synchronous_envelope.png'} <= names
    assert all(p.stat().st_size > 5000 for p in tmp_path.glob('*.png'))


def test_csv_and_wav_inputs_and_extra_family(tmp_path):
    x = gear_signal(spalled=(3,), noise_std=0.3, seed=3, fs_hz=16384.0)
    csv = tmp_path / 'a.csv'
    np.savetxt(csv, x[:, None], header='a_py', comments='')
    code, out, err = run(['analyze', str(csv), '--fs', '16384', '--rpm', '1500',
                          '--method', 'fk', '--family', 'BPFO=3.57', '--json'])
    assert code == 0, err
    assert json.loads(out)['fault_kind'] == 'single_tooth'
    wav = tmp_path / 'a.wav'
    wavfile.write(wav, 16384, (x / np.abs(x).max()).astype(np.float32))
    code, out, err = run(['analyze', str(wav), '--rpm', '1500', '--method', 'fk', '--json'])
    assert code == 0, err
    assert json.loads(out)['fs_hz'] == 16384.0


def test_bag_metadata_provides_rate_speed_and_teeth(tmp_path):
    bag = pytest.importorskip('gear_msgs_py.bag')
    x = gear_signal(spalled=(3, 4), noise_std=0.3, seed=4, rpm=3000.0)
    path = bag.write_frames_bag(tmp_path / 'bag', x.astype(np.float32), fs_hz=float(FS),
                                start_ns=10**18, channel='a_py', frame_size=4096,
                                metadata={'nominal_rpm': 3000.0, 'teeth_pinion': 16,
                                          'teeth_gear': 24})
    code, out, err = run(['analyze', str(path), '--method', 'fk', '--json'])
    assert code == 0, err
    d = json.loads(out)
    assert d['speed_source'] == 'rpm' and d['shaft_hz'] == pytest.approx(50.0)
    assert d['fault_kind'] == 'double_tooth' and d['h_estimate'] == 0


@pytest.mark.parametrize(('make', 'extra', 'match'), [
    (lambda p: None, ['--fs', '1000'], 'no such file'),
    (lambda p: p.write_text('1,2\nx,y\n'), ['--fs', '1000'], 'not a numeric table'),
    (lambda p: np.save(p, np.zeros((3, 3, 3))), ['--fs', '1000'], r'shape \(3, 3, 3\)'),
    (lambda p: np.save(p, np.zeros(100)), [], r'carries no sample rate.*; give it with --fs'),
    (lambda p: np.save(p, np.zeros(100)), ['--fs', '1000'], 'need at least 256'),
    (lambda p: p.write_bytes(b'RIFFjunk'), [], 'not a readable WAV'),
    (lambda p: p.write_text('x'), ['--fs', '1000'], "unsupported input type '.bin'"),
])
def test_bad_inputs_exit_2_naming_the_problem(tmp_path, make, extra, match):
    import re

    suffix = {'not a numeric table': '.csv', 'not a readable WAV': '.wav',
              "unsupported input type '.bin'": '.bin'}.get(match, '.npy')
    path = tmp_path / f'in{suffix}'
    make(path)
    code, out, err = run(['analyze', str(path), *extra, '--method', 'fk'])
    assert code == 2
    assert re.search(match, err), err
    assert str(path) in err or 'need at least' in err


def test_main_parses_and_exits_with_the_code(tmp_path):
    with pytest.raises(SystemExit) as exc:
        main(['analyze', str(tmp_path / 'missing.npy'), '--fs', '1000'])
    assert exc.value.code == 2


MFPT = Path(__file__).resolve().parents[3] / 'shared' / 'data' / 'mfpt_bearing'


def test_the_default_chain_is_the_established_one_and_ranks_candidates(h1_npy, tmp_path):
    code, out, err = run(['analyze', str(h1_npy), '--fs', str(FS), '--rpm', '1500', '--json'])
    assert code == 0, err
    d = json.loads(out)
    assert d['chain'] == 'established' and d['fault_family'] == 'pinion'
    assert d['fault_kind'] == 'double_tooth' and d['h_estimate'] == 1
    first = d['candidates'][0]
    assert first['family'] == 'pinion' and first['eligible']
    assert {'family', 'fundamental_hz', 'harmonics_found', 'sidebands_found',
            'score'} <= set(first)
    assert [c['family'] for c in d['candidates']][1] == 'gear'  # the runner-up
    code, out, _ = run(['analyze', str(h1_npy), '--fs', str(FS), '--rpm', '1500',
                        '--plot', str(tmp_path)])
    assert code == 0 and 'candidates       pinion' in out
    assert {'envelope_spectrum.png', 'synchronous_envelope.png'} <= {
        p.name for p in tmp_path.glob('*.png')}


def test_a_bearing_geometry_adds_its_defect_families(tmp_path):
    if not MFPT.is_dir():
        pytest.skip(f'MFPT records not found at {MFPT} (shared/data beside the repository)')
    path = tmp_path / 'or.npy'
    np.save(path, np.load(MFPT / 'outer_race_vload_2.npz')['g'])
    code, out, err = run(['analyze', str(path), '--fs', '48828', '--rpm', '1500', '--json',
                          '--bearing', 'n=8,d=0.235,D=1.245,angle=0'])
    assert code == 0, err
    d = json.loads(out)
    names = {c['family'] for c in d['candidates']}
    assert {'BPFO', 'BPFI', 'BSF', 'FTF', 'pinion', 'gear'} <= names
    assert d['fault_family'] == 'BPFO' and d['fault_kind'] == 'non_tooth'
    assert d['fault_frequency_hz'] == pytest.approx(3.245 * 25.0, rel=0.02)


@pytest.mark.parametrize('extra,match', [
    (['--bearing', 'n=8,d=0.235'], 'lacks D'),
    (['--bearing', 'n=8,d=2,D=1'], 'must be smaller than the pitch diameter'),
    (['--family', 'BPFO=3.2', '--bearing', 'n=8,d=0.235,D=1.245'],
     'BPFO family does not clash'),
])
def test_a_bad_bearing_exits_2_naming_the_problem(h1_npy, extra, match):
    code, _, err = run(['analyze', str(h1_npy), '--fs', str(FS), '--rpm', '1500', *extra])
    assert code == 2
    assert match in err


@pytest.fixture(scope='module')
def long_h1_npy(tmp_path_factory):
    path = tmp_path_factory.mktemp('cli_long') / 'h1_long.npy'
    # 6 s with noise three times the clean RMS: about -10 dB.
    np.save(path, gear_signal(spalled=(3, 5), noise_std=3.0, seed=5, duration_s=6.0))
    return path


def test_a_long_recording_gets_the_integrated_result_beside_the_window_chain(long_h1_npy):
    code, out, err = run(['analyze', str(long_h1_npy), '--fs', str(FS), '--rpm', '1500',
                          '--method', 'fk', '--json'])
    assert code == 0, err
    d = json.loads(out)
    assert 'fault_detected' in d  # the single-window chain is still there
    i = d['integrated']
    for key in ('integration_s', 'revolutions', 'h_estimate', 'tooth_positions', 'fm0', 'fm4',
                'na4', 'm6a', 'm8a', 'energy_ratio'):
        assert key in i
    assert i['fault_detected'] and i['faulty_shaft'] == 'pinion' and i['h_estimate'] == 1
    assert i['integration_s'] == pytest.approx(5.9, abs=0.1)
    assert i['revolutions'] >= 140
    assert i['angle_source'] == 'speed'
    assert i['tooth_positions'][1] - i['tooth_positions'][0] == pytest.approx(2.0, abs=0.25)


def test_window_only_keeps_the_single_window_report(long_h1_npy):
    code, out, err = run(['analyze', str(long_h1_npy), '--fs', str(FS), '--rpm', '1500',
                          '--method', 'fk', '--json', '--window-only'])
    assert code == 0, err
    assert 'integrated' not in json.loads(out)


def test_an_estimated_speed_is_followed_by_the_mesh_phase_and_the_text_names_h(long_h1_npy):
    code, out, err = run(['analyze', str(long_h1_npy), '--fs', str(FS), '--method', 'fk'])
    assert code == 0, err
    # Without a baseline the impulses are reported but not called a fault: on measured data
    # a healthy wheel's own pattern is flagged too (docs/accuracy.md, "Measured records").
    assert 'impulses like a double spall on the pinion, H = 1' in out
    assert 'no baseline, so not a verdict' in out and 'INTEGRATED FAULT' not in out
    assert 'pinion revolutions averaged' in out and 'FM4' in out


def test_a_baseline_is_saved_and_a_later_spall_is_a_fault_against_it(long_h1_npy, tmp_path):
    healthy = tmp_path / 'healthy.npy'
    np.save(healthy, gear_signal(noise_std=3.0, seed=6, duration_s=6.0))
    later = tmp_path / 'healthy_later.npy'
    np.save(later, gear_signal(noise_std=3.0, seed=7, duration_s=6.0))
    common = ['--fs', str(FS), '--rpm', '1500', '--method', 'fk']
    baseline = tmp_path / 'box.npz'
    code, _, err = run(['analyze', str(healthy), *common, '--save-baseline', str(baseline)])
    assert code == 0 and baseline.is_file(), err
    code, out, err = run(['analyze', str(long_h1_npy), *common, '--baseline', str(baseline)])
    assert code == 0, err
    assert 'INTEGRATED FAULT double spall on the pinion, H = 1' in out
    assert 'against the baseline (turned by' in out
    code, out, err = run(['analyze', str(later), *common, '--baseline', str(baseline)])
    assert code == 0, err
    assert 'integrated       no spall impulse' in out and 'against the baseline' in out


def test_a_one_window_recording_has_no_integrated_result(h1_npy):
    code, out, _ = run(['analyze', str(h1_npy), '--fs', str(FS), '--rpm', '1500',
                        '--method', 'fk', '--json'])
    assert code == 0
    assert 'integrated' not in json.loads(out)


def test_a_given_config_file_is_read_including_its_window(long_h1_npy, tmp_path):
    # --config PATH used to crash (the path stayed a str) before any diagnosis.
    from gear_diag_node.parameters import default_config_path

    text = default_config_path().read_text()
    assert 'window_s: 1.0' in text
    for window_s, integrated in ((1.0, True), (10.0, False)):
        cfg = tmp_path / f'diag_{window_s:g}.yaml'
        cfg.write_text(text.replace('window_s: 1.0', f'window_s: {window_s}'))
        code, out, err = run(['analyze', str(long_h1_npy), '--fs', str(FS), '--rpm', '1500',
                              '--method', 'fk', '--json', '--config', str(cfg)])
        assert code == 0, err
        assert ('integrated' in json.loads(out)) is integrated
