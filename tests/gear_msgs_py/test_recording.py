import numpy as np
import pytest
from scipy.io import savemat, wavfile

from gear_msgs_py.recording import G_MS2, RecordingError, load_recording


def test_npy_csv_wav_and_mat_give_the_same_samples(tmp_path):
    x = np.sin(np.linspace(0, 20, 1000))
    np.save(tmp_path / 'a.npy', x)
    np.savetxt(tmp_path / 'a.csv', np.column_stack([x, 2 * x]), delimiter=',',
               header='a_py,a_px', comments='')
    wavfile.write(tmp_path / 'a.wav', 12800, x.astype(np.float32))
    savemat(tmp_path / 'a.mat', {'accel': x})
    npy = load_recording(tmp_path / 'a.npy', fs_hz=12800)
    csv = load_recording(tmp_path / 'a.csv', fs_hz=12800, column='a_py')
    wav = load_recording(tmp_path / 'a.wav')
    mat = load_recording(tmp_path / 'a.mat', fs_hz=12800)
    for rec in (npy, csv, wav, mat):
        np.testing.assert_allclose(rec.samples, x, rtol=1e-6, atol=1e-7)
        assert rec.fs_hz == 12800.0
    assert csv.column == 'a_py' and mat.column == 'accel'
    assert load_recording(tmp_path / 'a.csv', fs_hz=1, column=1).samples[5] == pytest.approx(
        2 * x[5])


def test_g_is_converted_to_si(tmp_path):
    np.save(tmp_path / 'g.npy', np.ones(10))
    assert load_recording(tmp_path / 'g.npy', fs_hz=1e3, unit='g').samples[0] == G_MS2


@pytest.mark.parametrize(('name', 'content', 'kwargs', 'match'), [
    ('x.npy', np.ones(10), {}, r'sample rate is not stored in .npy files; give fs_hz'),
    ('x.npy', np.ones((10, 3)), {'fs_hz': 1.0}, r'3 columns .*choose one with column='),
    ('x.npy', np.ones((10, 3)), {'fs_hz': 1.0, 'column': 5}, r'column=5 out of range 0..2'),
    ('x.npy', np.array([1.0, np.nan, 2.0]), {'fs_hz': 1.0},
     r"column '0'\[1\] = nan is not finite \(1 non-finite samples in total\)"),
    ('x.npy', np.ones(10), {'fs_hz': -5.0}, r'fs_hz=-5.0 must be a positive'),
    ('x.npy', np.ones(10), {'fs_hz': 1.0, 'unit': 'furlong'}, r"unit='furlong' is not supp"),
    ('x.xlsx', None, {'fs_hz': 1.0}, r"unsupported file type '.xlsx'"),
    ('missing.npy', None, {'fs_hz': 1.0}, r'no such file'),
])
def test_bad_recordings_raise_naming_the_problem(tmp_path, name, content, kwargs, match):
    path = tmp_path / name
    if content is not None:
        np.save(path, content)
    elif name.endswith('.xlsx'):
        path.write_text('x')
    with pytest.raises(RecordingError, match=match):
        load_recording(path, **kwargs)


def test_csv_with_text_cells_and_wav_rate_mismatch(tmp_path):
    (tmp_path / 'b.csv').write_text('a\n1\nfoo\n')
    with pytest.raises(RecordingError, match=r'not a numeric table'):
        load_recording(tmp_path / 'b.csv', fs_hz=1)
    wavfile.write(tmp_path / 'b.wav', 8000, np.zeros(100, np.int16))
    with pytest.raises(RecordingError, match=r'fs_hz=9000 given but the WAV header says 8000'):
        load_recording(tmp_path / 'b.wav', fs_hz=9000)
