"""Tests of ``gear-sim import`` (gear_sim_node.import_cli), called as a plain function."""

from __future__ import annotations

import argparse
import hashlib
import io
import wave

import numpy as np
import pytest
from scipy.io import savemat

from gear_msgs_py.bag import read_frames_bag
from gear_sim_node import import_cli

G = 9.80665


def _run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog='gear-sim')
    sub = parser.add_subparsers(dest='command', required=True)
    import_cli.add_parser(sub)
    args = parser.parse_args(['import', *map(str, argv)])
    assert args.func is import_cli.run
    return import_cli.run(args)


def _signal(n: int = 5000) -> np.ndarray:
    t = np.arange(n) / 25600.0
    return (0.5 * np.sin(2 * np.pi * 400 * t)).astype(np.float64)


def test_csv_in_g_becomes_a_bag_in_m_s2_with_its_metadata(tmp_path, capsys):
    x = _signal()
    src = tmp_path / 'run1.csv'
    rows = ''.join(f'{i / 25600},{v!r}\n' for i, v in enumerate(x.tolist()))
    src.write_text('time,acc_y\n' + rows)
    digest = hashlib.sha256(src.read_bytes()).hexdigest()
    code = _run([src, tmp_path / 'bag', '--fs', 25600, '--column', 'acc_y', '--unit', 'g',
                 '--teeth-pinion', 16, '--teeth-gear', 24, '--rpm', 1500,
                 '--sensor-location', 'pinion bearing, y', '--meta', 'operator=A. Smith',
                 '--start-ns', 1_000_000_000, '--frame-size', 1024, '--no-progress'])
    assert code == 0
    assert '5000 samples, 0.195 s at 25600 Hz' in capsys.readouterr().out
    rec = read_frames_bag(tmp_path / 'bag')
    np.testing.assert_allclose(rec.samples, (x * G).astype(np.float32), rtol=0, atol=0)
    assert rec.fs_hz == 25600.0 and rec.start_ns == 1_000_000_000 and len(rec.frames) == 5
    m = rec.metadata
    assert (m['teeth_pinion'], m['teeth_gear'], m['nominal_rpm']) == ('16', '24', '1500.0')
    assert m['source_column'] == 'acc_y' and m['source_unit'] == 'g'
    assert m['unit_conversion'] == 'x 9.80665 (g to m/s^2)'
    assert m['source_sha256'] == digest and m['operator'] == 'A. Smith'
    assert m['sensor_location'] == 'pinion bearing, y' and m['source'] == 'measured'
    assert hashlib.sha256(src.read_bytes()).hexdigest() == digest  # input untouched


def test_wav_npy_and_mat_are_imported(tmp_path):
    x = _signal(3000)
    pcm = np.round(x * 32767).astype('<i2')
    buf = io.BytesIO()
    with wave.open(buf, 'wb') as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(48000)
        w.writeframes(pcm.tobytes())
    (tmp_path / 'a.wav').write_bytes(buf.getvalue())
    np.save(tmp_path / 'a.npy', np.stack([x, 2 * x], axis=1))
    savemat(tmp_path / 'a.mat', {'acc': x, 'info': 'x'})
    assert _run([tmp_path / 'a.wav', tmp_path / 'w', '--no-progress']) == 0
    assert _run([tmp_path / 'a.npy', tmp_path / 'n', '--fs', 1e4, '--column', 1,
                 '--no-progress']) == 0
    assert _run([tmp_path / 'a.mat', tmp_path / 'm', '--fs', 1e4, '--column', 'acc',
                 '--no-progress']) == 0
    wav = read_frames_bag(tmp_path / 'w')
    assert wav.fs_hz == 48000.0 and wav.metadata['fs_basis'] == 'WAV header'
    np.testing.assert_allclose(wav.samples, pcm / 32767, atol=1e-7)
    np.testing.assert_array_equal(read_frames_bag(tmp_path / 'n').samples,
                                  (2 * x).astype(np.float32))
    np.testing.assert_array_equal(read_frames_bag(tmp_path / 'm').samples, x.astype(np.float32))
    assert 'modification time' in read_frames_bag(tmp_path / 'm').metadata['assumptions']


@pytest.mark.parametrize(('content', 'args', 'message'), [
    ('1.0\n2.0\n3.0\n', [], r'sample rate is not stored in \.csv files; give fs_hz'),
    ('a,b\n1,2\nnan,3\n4,5\n', ['--fs', 100, '--column', 'a'],
     r"column 'a'\[1\] = nan is not finite \(1 non-finite samples in total\)"),
    ('a,b\n1,2\n3,4\n', ['--fs', 100, '--column', 'c'], r"column='c' not found"),
    ('a,b\n1,2\n3,4\n', ['--fs', 100], r"2 columns \['a', 'b'\]; choose one with column="),
    ('a,b\n1,x\n3,4\n', ['--fs', 100, '--column', 'a'], 'not a numeric table'),
])
def test_bad_recordings_fail_with_a_clear_message_and_write_nothing(tmp_path, capsys,
                                                                     content, args, message):
    src = tmp_path / 'rec.csv'
    src.write_text(content)
    assert _run([src, tmp_path / 'out', '--no-progress', *args]) == 1
    assert __import__('re').search(message, capsys.readouterr().err)
    assert not (tmp_path / 'out').exists()


def test_npy_without_fs_and_missing_file_are_errors(tmp_path, capsys):
    np.save(tmp_path / 'x.npy', _signal(100))
    assert _run([tmp_path / 'x.npy', tmp_path / 'out']) == 1
    assert 'give fs_hz' in capsys.readouterr().err
    assert _run([tmp_path / 'missing.csv', tmp_path / 'out', '--fs', 10]) == 1
    assert 'no such file' in capsys.readouterr().err


def test_an_existing_output_is_refused_unless_overwrite(tmp_path, capsys):
    np.save(tmp_path / 'x.npy', _signal(100))
    base = [tmp_path / 'x.npy', tmp_path / 'out', '--fs', 1000, '--no-progress']
    assert _run(base) == 0
    assert _run(base) == 1
    assert 'exists already; pass overwrite=True' in capsys.readouterr().err
    assert _run([*base, '--overwrite']) == 0
    assert _run([tmp_path / 'x.npy', tmp_path / 'x.npy', '--fs', 1000]) == 1
    assert 'is the input file' in capsys.readouterr().err
    assert np.load(tmp_path / 'x.npy').shape == (100,)


def test_reserved_metadata_keys_and_bad_numbers_are_rejected(tmp_path, capsys):
    np.save(tmp_path / 'x.npy', _signal(100))
    assert _run([tmp_path / 'x.npy', tmp_path / 'o', '--fs', 1000, '--meta', 'fs_hz=3']) == 1
    assert "--meta keys ['fs_hz'] are set from the data" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        _run([tmp_path / 'x.npy', tmp_path / 'o', '--fs', '-5'])
    assert "'-5' must be a positive finite number" in capsys.readouterr().err
