"""The hand-written CDR of the bags against the rosbags typestore and rclpy, byte for byte.

:mod:`gear_msgs_py.bag.cdr` writes and reads LaserScan frames and the metadata
DiagnosticStatus without a typestore (start-up, issue 12 target 4). These tests draw the
fields that move the layout (string lengths around every alignment, 1 to 5000 samples,
non-ASCII text, +-inf full scales, float32 rounding, stamps near the int32 limit) and
require the same bytes as rosbags' ``serialize_cdr``, the same schema text and hash as its
``generate_msgdef`` and ``hash_rihs01``, and, for frames, rclpy's ``serialize_message`` of
the live codec but for its padding bytes (Fast CDR does not clear them); read back, the
fields equal rosbags' ``deserialize_cdr`` in either byte order, and every truncation is a
clear error.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from gear_msgs_py.bag.cdr import SCHEMAS, frame_to_cdr, metadata_to_cdr, status_values, typestore
from gear_msgs_py.bag.layout import FRAMES_TYPE, METADATA_TYPE
from gear_msgs_py.codec import Frame, decode_frame, encode_frame, laser_scan_fields
from gear_msgs_py.metadata import METADATA_STATUS_NAME

ALPHABET = list('abcXYZ019_-/ .[]') + ['é', 'µ', '²', '→', '齿', '🙂']


def _text(rng: np.random.Generator, max_len: int) -> str:
    return ''.join(rng.choice(ALPHABET, size=int(rng.integers(0, max_len + 1))))


def _rosbags_frame_cdr(frame: Frame) -> bytes:
    t = typestore()
    f = laser_scan_fields(frame)
    msg = t.laser_scan(
        header=t.header(stamp=t.time(sec=f.sec, nanosec=f.nanosec), frame_id=f.frame_id),
        angle_min=f.angle_min, angle_max=f.angle_max, angle_increment=f.angle_increment,
        time_increment=f.time_increment, scan_time=f.scan_time, range_min=f.range_min,
        range_max=f.range_max, ranges=f.ranges, intensities=np.empty(0, dtype=np.float32))
    return bytes(t.store.serialize_cdr(msg, FRAMES_TYPE))


def _rosbags_status_cdr(metadata: dict[str, str], summary: str, hardware_id: str) -> bytes:
    t = typestore()
    msg = t.status(level=t.status.OK, name=METADATA_STATUS_NAME, message=summary,
                   hardware_id=hardware_id,
                   values=[t.key_value(key=k, value=v) for k, v in metadata.items()])
    return bytes(t.store.serialize_cdr(msg, METADATA_TYPE))


def _random_frame(rng: np.random.Generator) -> Frame:
    n = int(rng.choice([1, 2, 3, 5, 7, int(rng.integers(1, 5000))]))
    channel = ''.join(rng.choice(list('abcdefgh_0123'), size=int(rng.integers(1, 12))))
    fs = float(rng.choice([65536.0, 51200.0, 12800.0, 44100.0, 25600.5, 1.0e6 / 3.0]))
    full_scale = float(rng.choice([math.inf, 50.0, 490.3325, 1.0e4]))
    lim = min(full_scale, 1.0e3)
    samples = rng.uniform(-lim, lim, n).astype(np.float32)
    stamp = int(rng.choice([0, 123, 1_704_067_200_000_000_001, 2**31 * 10**9 - 1,
                            int(rng.integers(0, 2**62))]))
    stamp = min(stamp, 2**31 * 10**9 - 1)  # int32 seconds
    return Frame(samples=samples, stamp_ns=stamp, fs_hz=fs, channel=channel,
                 full_scale_ms2=full_scale)


def _zero_padding(raw: bytes, frame: Frame) -> bytes:
    """rclpy's bytes with the padding after ``frame_id`` zeroed.

    Fast CDR leaves padding bytes as they were in its buffer (seen: 0x37 0xcf after a 10-byte
    frame_id); rosbags and this writer put zeros. A reader skips them either way.
    """
    end = 4 + 8 + 4 + len(laser_scan_fields(frame).frame_id.encode()) + 1
    pad = -(end - 4) % 4
    return raw[:end] + bytes(pad) + raw[end + pad:]


@pytest.mark.parametrize('seed', range(40))
def test_frames_are_the_bytes_rosbags_and_rclpy_write(seed):
    from rclpy.serialization import serialize_message

    frame = _random_frame(np.random.default_rng(seed))
    ours = frame_to_cdr(frame)
    assert ours == _rosbags_frame_cdr(frame)
    assert ours == _zero_padding(bytes(serialize_message(encode_frame(frame))), frame)
    back = decode_frame(typestore().store.deserialize_cdr(ours, FRAMES_TYPE))
    assert back.stamp_ns == frame.stamp_ns and back.channel == frame.channel
    np.testing.assert_array_equal(back.samples, frame.samples)


@pytest.mark.parametrize('seed', range(40))
def test_metadata_is_the_bytes_rosbags_writes(seed):
    rng = np.random.default_rng(1000 + seed)
    meta = {f'{_text(rng, 6)}{k}': _text(rng, 9) for k in range(int(rng.integers(0, 9)))}
    summary, hardware_id = _text(rng, 7), _text(rng, 5)
    ours = metadata_to_cdr(meta, summary, hardware_id)
    assert ours == _rosbags_status_cdr(meta, summary, hardware_id)
    assert status_values(ours) == meta
    msg = typestore().store.deserialize_cdr(ours, METADATA_TYPE)
    assert (msg.level, msg.name, msg.message, msg.hardware_id) == \
        (0, METADATA_STATUS_NAME, summary, hardware_id)


def test_every_string_length_modulo_the_alignment():
    # The string lengths 0..8 put the next 4-byte field at every offset modulo 4.
    for k in range(9):
        frame = Frame(samples=np.arange(3, dtype=np.float32), stamp_ns=5, fs_hz=65536.0,
                      channel='c' * (k + 1))
        assert frame_to_cdr(frame) == _rosbags_frame_cdr(frame), k
        meta = {'k' * k: 'v' * (8 - k), '': 'x' * k}
        assert metadata_to_cdr(meta, 's' * k, 'h' * (k % 3)) == \
            _rosbags_status_cdr(meta, 's' * k, 'h' * (k % 3)), k


def test_the_schemas_are_the_typestores():
    store = typestore().store
    for name in (FRAMES_TYPE, METADATA_TYPE):
        msgdef, encoding = store.generate_msgdef(name, ros_version=2)
        assert SCHEMAS[name].msgdef == msgdef, name
        assert SCHEMAS[name].rihs01 == store.hash_rihs01(name), name
        assert encoding  # rosbags' md5 of the text: not recorded by rosbag2 in MCAP


def test_a_bag_is_written_and_read_without_rosbags_or_the_ros_message_classes(tmp_path):
    import json
    import subprocess
    import sys

    code = ('import numpy as np\n'
            'from gear_msgs_py.bag import read_frames_bag, write_frames_bag\n'
            f'path = write_frames_bag({str(tmp_path / "b")!r}, np.arange(4096, dtype=np.float32), '
            'fs_hz=65536.0, start_ns=0, channel="a_py", frame_size=1024, metadata={})\n'
            'assert (read_frames_bag(path).samples == np.arange(4096)).all()\n'
            'import json, sys\nprint(json.dumps(sorted(sys.modules)))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout
    loaded = {name.split('.')[0] for name in json.loads(out.splitlines()[-1])}
    heavy = {'rosbags', 'sensor_msgs', 'diagnostic_msgs', 'builtin_interfaces', 'rclpy'}
    assert not loaded & heavy, sorted(loaded & heavy)


# ------------------------------------------------------------------------------- reading


@pytest.mark.parametrize('seed', range(20))
@pytest.mark.parametrize('little_endian', [True, False])
def test_frames_read_back_as_rosbags_reads_them(seed, little_endian):
    from gear_msgs_py.bag.cdr import laser_scan_from_cdr

    frame = _random_frame(np.random.default_rng(2000 + seed))
    t = typestore()
    raw = frame_to_cdr(frame)
    if not little_endian:  # what a big-endian writer would send: rosbags writes it
        raw = bytes(t.store.serialize_cdr(t.store.deserialize_cdr(raw, FRAMES_TYPE),
                                          FRAMES_TYPE, little_endian=False))
    ours, ref = laser_scan_from_cdr(raw), t.store.deserialize_cdr(raw, FRAMES_TYPE)
    assert (ours.header.stamp.sec, ours.header.stamp.nanosec, ours.header.frame_id) == \
        (ref.header.stamp.sec, ref.header.stamp.nanosec, ref.header.frame_id)
    for name in ('angle_min', 'angle_max', 'angle_increment', 'time_increment', 'scan_time',
                 'range_min', 'range_max'):
        a, b = getattr(ours, name), getattr(ref, name)
        assert a == b or (math.isnan(a) and math.isnan(b)), name
    np.testing.assert_array_equal(ours.ranges, ref.ranges)
    assert ours.intensities.shape == (0,)
    back = decode_frame(ours)
    assert back.stamp_ns == frame.stamp_ns
    # The period travels as float32: integer rates come back exactly, others to its precision.
    assert back.fs_hz == frame.fs_hz if frame.fs_hz.is_integer() else \
        math.isclose(back.fs_hz, frame.fs_hz, rel_tol=1e-7)
    np.testing.assert_array_equal(back.samples, frame.samples)


def test_rclpy_bytes_with_their_padding_read_back():
    from rclpy.serialization import serialize_message

    from gear_msgs_py.bag.cdr import laser_scan_from_cdr

    for seed in range(10):
        frame = _random_frame(np.random.default_rng(3000 + seed))
        back = decode_frame(laser_scan_from_cdr(serialize_message(encode_frame(frame))))
        assert back.channel == frame.channel and back.stamp_ns == frame.stamp_ns
        np.testing.assert_array_equal(back.samples, frame.samples)


def test_every_cut_and_a_foreign_header_are_clear_errors():
    from gear_msgs_py.bag.cdr import laser_scan_from_cdr
    from gear_msgs_py.errors import FrameError

    frame = Frame(samples=np.arange(5, dtype=np.float32), stamp_ns=7, fs_hz=65536.0,
                  channel='a_py')
    raw = frame_to_cdr(frame)
    meta = metadata_to_cdr({'fs_hz': '65536', 'é': 'µ'}, 'summary', 'hw')
    for decode, data in ((laser_scan_from_cdr, raw), (status_values, meta)):
        for cut in range(len(data)):
            with pytest.raises(FrameError, match='malformed') as info:
                decode(data[:cut])
            assert info.value.kind == 'malformed'
        with pytest.raises(FrameError, match='encapsulation header'):
            decode(b'\x00\x07\x00\x00' + data[4:])  # XCDR2: not what ROS 2 Jazzy sends
    # A length past the end (a hostile publisher): an error, not a huge allocation.
    hostile = bytearray(raw)
    hostile[16 + 12 + 28:16 + 12 + 32] = (2**31).to_bytes(4, 'little')
    with pytest.raises(FrameError, match='run past its end'):
        laser_scan_from_cdr(bytes(hostile))
