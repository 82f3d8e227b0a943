"""gear-sim synth / tvms called as plain functions."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from gear_sim_node.cli import build_parser, main


def _run(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


def test_synth_npy_writes_samples_and_ground_truth(tmp_path: Path) -> None:
    rc = _run(['synth', '--out', str(tmp_path), '--rpm', '1500', '--spalled-teeth', '0,2',
               '--duration', '0.05', '--format', 'npy', '--quiet'])
    assert rc == 0
    a = np.load(tmp_path / 'a_py.npy')
    assert a.shape == (3277,) and np.isfinite(a).all() and a.std() > 1.0
    meta = json.loads((tmp_path / 'meta.json').read_text())
    assert meta['spalled_teeth'] == [0, 2] and meta['h'] == 1 and meta['teeth_pinion'] == 16
    assert meta['nominal_rpm'] == 1500.0 and meta['fs_hz'] == 65536.0


def test_synth_csv_with_torque_and_noise(tmp_path: Path) -> None:
    rc = _run(['synth', '--out', str(tmp_path), '--duration', '0.01', '--format', 'csv',
               '--torque', '30', '--noise', '2', '--seed', '1', '--quiet'])
    assert rc == 0
    data = np.loadtxt(tmp_path / 'a_py.csv', delimiter=',', skiprows=1)
    assert data.shape == (655, 2)
    meta = json.loads((tmp_path / 'meta.json').read_text())
    assert meta['load_torque_nm'] == pytest.approx(45.0)


def test_synth_bag_round_trips(tmp_path: Path) -> None:
    from gear_msgs_py.bag import read_frames_bag

    out = tmp_path / 'bag'
    rc = _run(['synth', '--out', str(out), '--duration', '0.1', '--spalled-teeth', '3',
               '--quiet'])
    assert rc == 0
    rec = read_frames_bag(out)
    assert rec.fs_hz == 65536.0 and len(rec.samples) == 6554
    assert rec.metadata['spalled_teeth'] == '3'


def test_synth_refuses_to_overwrite(tmp_path: Path) -> None:
    argv = ['synth', '--out', str(tmp_path), '--duration', '0.01', '--format', 'npy',
            '--quiet']
    assert _run(argv) == 0
    assert _run(argv) == 1


def test_synth_rejects_bad_rpm(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc = _run(['synth', '--out', str(tmp_path), '--rpm', '-3', '--format', 'npy', '--quiet'])
    assert rc == 2
    assert 'rpm' in capsys.readouterr().err


def test_bad_tooth_list_is_a_usage_error() -> None:
    with pytest.raises(SystemExit):
        main(['synth', '--out', 'x', '--spalled-teeth', 'a,b'])


def test_tvms_plots_and_prints_summary(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                       ) -> None:
    png = tmp_path / 'k.png'
    assert _run(['tvms', '--spalled-teeth', '0,2', '--plot', str(png)]) == 0
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    summary = json.loads(capsys.readouterr().out)
    assert 1e8 < summary['mean_n_per_m'] < 3e8 and summary['spalled_teeth'] == [0, 2]
