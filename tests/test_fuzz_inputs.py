"""Hostile input, fuzzed: every reader users feed fails with a one-line project error.

Over 10^4 mutated inputs (truncated, bit-flipped, overwritten, grown, with huge header
fields, with fields of the wrong type) go through the frame decoder, the recording reader
behind ``gear-sim import`` and ``gear-diag analyze`` (.npy, .csv, .wav, .mat) and the bag
reader. Each either reads (a mutation may leave a valid file) or raises an error of the
suite (:class:`gear_msgs_py.errors.GearError`) whose message is one line; nothing else
escapes, nothing hangs (pytest-timeout). A sample of them goes through the command lines
themselves: exit code 1 or 2 and one line on stderr, never a traceback.
"""

from __future__ import annotations

import io
import shutil
import struct
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from gear_msgs_py.errors import GearError

SEED = 20261215
N_SAMPLES = 2048
FS = 8192.0


def _mutate(data: bytes, rng: np.random.Generator) -> bytes:
    """One random mutation of ``data``: truncate, flip bits, overwrite, insert, or a huge field."""
    b = bytearray(data)
    op = int(rng.integers(0, 6))
    if op == 0 and b:  # truncate
        return bytes(b[:int(rng.integers(0, len(b)))])
    if op == 1 and b:  # flip 1..16 bits
        for _ in range(int(rng.integers(1, 17))):
            i = int(rng.integers(0, len(b)))
            b[i] ^= 1 << int(rng.integers(0, 8))
        return bytes(b)
    if op == 2 and b:  # overwrite a run with random bytes
        i = int(rng.integers(0, len(b)))
        n = int(rng.integers(1, 64))
        b[i:i + n] = rng.integers(0, 256, size=min(n, len(b) - i), dtype=np.uint8).tobytes()
        return bytes(b)
    if op == 3:  # insert garbage
        i = int(rng.integers(0, len(b) + 1))
        return bytes(b[:i]) + rng.integers(0, 256, size=int(rng.integers(1, 256)),
                                           dtype=np.uint8).tobytes() + bytes(b[i:])
    if op == 4 and len(b) >= 8:  # a huge length / count field somewhere in the first bytes
        i = int(rng.integers(0, min(len(b) - 8, 512) + 1))
        b[i:i + 8] = struct.pack('<Q', int(rng.choice([2**31 - 1, 2**32 - 1, 2**63 - 1,
                                                      10**12])))
        return bytes(b)
    return bytes(b[::-1]) if op == 5 else bytes(b)


def _assert_project_error(call, label: str) -> bool:
    """Run ``call()``; True if it raised a one-line GearError, False if it read fine."""
    try:
        call()
    except GearError as exc:
        text = str(exc)
        assert text and '\n' not in text, (label, text)
        return True
    except MemoryError:  # pragma: no cover - would be a bug: a header field believed blindly
        pytest.fail(f'{label}: MemoryError (a size field was trusted)')
    return False


# ------------------------------------------------------------------------- frame decoder

def _good_scan(rng: np.random.Generator) -> SimpleNamespace:
    from gear_msgs_py.codec import Frame, encode_frame

    msg = encode_frame(Frame(samples=rng.normal(size=256).astype(np.float32),
                             stamp_ns=int(rng.integers(0, 2**62)), fs_hz=65536.0))
    return SimpleNamespace(
        header=SimpleNamespace(stamp=SimpleNamespace(sec=msg.header.stamp.sec,
                                                     nanosec=msg.header.stamp.nanosec),
                               frame_id=msg.header.frame_id),
        time_increment=msg.time_increment, scan_time=msg.scan_time, range_min=msg.range_min,
        range_max=msg.range_max, ranges=bytes(msg.ranges), angle_min=0.0, angle_max=0.0,
        angle_increment=0.0, intensities=[])


_HOSTILE_VALUES = [None, 'x', b'\x00' * 7, -1, 0, 2**64, -2**63, float('nan'), float('inf'),
                   -float('inf'), 1e308, [], [1, 2], {'a': 1}, object(), '[m/s^2]', 'a[m/s^2',
                   'a_py[m/s^2]', 'a py[m/s^2]', '\udcff[m/s^2]']


def test_ten_thousand_mutated_frames_give_frame_errors_or_valid_frames():
    from gear_msgs_py.codec import FRAME_ERROR_KINDS, decode_frame
    from gear_msgs_py.errors import FrameError

    rng = np.random.default_rng(SEED)
    errors = 0
    fields = ['header.stamp.sec', 'header.stamp.nanosec', 'header.frame_id', 'time_increment',
              'scan_time', 'range_min', 'range_max', 'ranges', 'header', 'header.stamp']
    for k in range(10_000):
        msg = _good_scan(rng)
        for _ in range(int(rng.integers(1, 4))):
            path = fields[int(rng.integers(0, len(fields)))].split('.')
            target = msg
            for part in path[:-1]:
                target = getattr(target, part, None)
            if not isinstance(target, SimpleNamespace):
                continue
            if path[-1] == 'ranges' and isinstance(getattr(msg, 'ranges', None), bytes) \
                    and rng.random() < 0.7:
                value = _mutate(msg.ranges, rng)
            else:
                value = _HOSTILE_VALUES[int(rng.integers(0, len(_HOSTILE_VALUES)))]
            if rng.random() < 0.1 and hasattr(target, path[-1]):
                delattr(target, path[-1])
            else:
                setattr(target, path[-1], value)
        try:
            decode_frame(msg, expected_fs_hz=65536.0 if k % 2 else None)
        except FrameError as exc:
            errors += 1
            assert exc.kind in FRAME_ERROR_KINDS, (exc.kind, str(exc))
            assert '\n' not in str(exc)
    assert errors > 8_000  # nearly every mutation is caught


# --------------------------------------------------------------------- recording readers

def _recording_seeds(tmp: Path) -> dict[str, Path]:
    from scipy.io import savemat, wavfile

    rng = np.random.default_rng(1)
    x = rng.normal(size=N_SAMPLES)
    paths = {}
    paths['npy'] = tmp / 'seed.npy'
    np.save(paths['npy'], x)
    paths['csv'] = tmp / 'seed.csv'
    buf = io.StringIO()
    buf.write('t,a_py\n')
    for i, v in enumerate(x[:512]):
        buf.write(f'{i / FS:.6f},{v:.6f}\n')
    paths['csv'].write_text(buf.getvalue())
    paths['wav'] = tmp / 'seed.wav'
    wavfile.write(paths['wav'], int(FS), (x * 3000).astype(np.int16))
    paths['mat'] = tmp / 'seed.mat'
    savemat(paths['mat'], {'a_py': x})
    return paths


@pytest.mark.parametrize('kind', ['npy', 'csv', 'wav', 'mat'])
def test_mutated_recordings_give_recording_errors_or_read(kind, tmp_path):
    from gear_msgs_py.recording import load_recording

    seed = _recording_seeds(tmp_path)[kind]
    data = seed.read_bytes()
    rng = np.random.default_rng(SEED + ['npy', 'csv', 'wav', 'mat'].index(kind))
    column = 'a_py' if kind in ('csv', 'mat') else None
    caught = 0
    n = 1_000
    for k in range(n):
        path = tmp_path / f'm{k % 8}.{kind}'
        mutated = data
        for _ in range(int(rng.integers(1, 4))):
            mutated = _mutate(mutated, rng)
        path.write_bytes(mutated)
        caught += _assert_project_error(
            lambda path=path: load_recording(path, fs_hz=None if kind == 'wav' else FS,
                                             column=column), f'{kind} #{k}')
    assert caught > 0.3 * n


# ------------------------------------------------------------------------------ bag reader

@pytest.fixture(scope='module')
def seed_bag(tmp_path_factory) -> Path:
    from gear_msgs_py.bag import write_frames_bag

    path = tmp_path_factory.mktemp('bags') / 'seed_bag'
    rng = np.random.default_rng(2)
    write_frames_bag(path, rng.normal(size=8 * 1024).astype(np.float32), fs_hz=FS,
                     frame_size=1024, start_ns=10**18, channel='a_py',
                     metadata={'teeth_pinion': 16, 'teeth_gear': 24})
    return path


def test_three_thousand_mutated_bags_give_bag_errors_or_read(seed_bag, tmp_path):
    from gear_msgs_py.bag import read_frames_bag

    mcap = next(seed_bag.glob('*.mcap'))
    meta = seed_bag / 'metadata.yaml'
    rng = np.random.default_rng(SEED + 7)
    caught = 0
    n = 3_000
    for k in range(n):
        bag = tmp_path / f'bag{k % 4}'
        if bag.exists():
            shutil.rmtree(bag)
        shutil.copytree(seed_bag, bag)
        which = int(rng.integers(0, 4))
        if which < 3:  # the MCAP itself (most of the content)
            target = bag / mcap.name
            target.write_bytes(_mutate(target.read_bytes(), rng))
        else:
            target = bag / meta.name
            target.write_bytes(_mutate(target.read_bytes(), rng))
        caught += _assert_project_error(lambda bag=bag: read_frames_bag(bag), f'bag #{k}')
    assert caught > 0.5 * n


# ------------------------------------------------------------------------ the command lines

@pytest.mark.parametrize('tool', ['gear-diag analyze', 'gear-sim import'])
def test_mutated_inputs_through_the_command_lines_exit_1_or_2_with_one_line(
        tool, tmp_path, capsys, seed_bag):
    from gear_diag_node.cli import main as diag_main
    from gear_sim_node.cli import main as sim_main

    seeds = _recording_seeds(tmp_path)
    seeds['bag'] = seed_bag
    rng = np.random.default_rng(SEED + 11)
    failures = 0
    for k in range(120):
        kind = ['npy', 'csv', 'wav', 'mat', 'bag'][k % 5]
        if kind == 'bag':
            path = tmp_path / f'cli_bag{k}'
            shutil.copytree(seed_bag, path)
            target = next(path.glob('*.mcap'))
            target.write_bytes(_mutate(target.read_bytes(), rng))
        else:
            path = tmp_path / f'cli{k}.{kind}'
            path.write_bytes(_mutate(seeds[kind].read_bytes(), rng))
        extra = [] if kind in ('wav', 'bag') else ['--fs', str(FS)]
        if kind in ('csv', 'mat'):
            extra += ['--column', 'a_py']
        if tool == 'gear-diag analyze':
            if kind == 'bag':
                argv = ['analyze', str(path), '--json']
            else:
                argv = ['analyze', str(path), '--json', '--rpm', '1500', *extra]
            run = diag_main
        else:
            if kind == 'bag':
                continue  # gear-sim import takes recordings, not bags
            argv = ['import', str(path), str(tmp_path / f'out{k}'), *extra, '--teeth-pinion',
                    '16', '--teeth-gear', '24', '--rpm', '1500']
            run = sim_main
        with pytest.raises(SystemExit) as done:
            run(argv)
            raise SystemExit(0)
        err = capsys.readouterr().err
        code = done.value.code or 0
        assert code in (0, 1, 2), (argv, code, err)
        assert 'Traceback' not in err, err
        if code:
            failures += 1
            lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith(
                ('import ', '\r'))]
            assert len(lines) == 1, (argv, err)
    assert failures > 20
