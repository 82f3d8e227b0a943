import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from gear_msgs_py.codec import (
    Continuity,
    ContinuityChecker,
    Frame,
    FrameStamper,
    decode_frame,
    encode_frame,
    parse_frame_id,
)
from gear_msgs_py.errors import FrameError, GearError

finite_f32 = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, width=32)
sample_arrays = hnp.arrays(np.float32, st.integers(1, 5000), elements=finite_f32)
rates = st.sampled_from([65536.0, 51200.0, 25600.0, 12800.0, 48000.0, 44100.0, 20000.0, 1000.0])
stamps = st.integers(0, 2**62)
channels = st.from_regex(r'[A-Za-z0-9_][A-Za-z0-9_/.\-]{0,20}', fullmatch=True)


@settings(max_examples=200, deadline=None)
@given(samples=sample_arrays, stamp_ns=stamps, fs_hz=rates, channel=channels)
def test_encode_decode_round_trips_bit_exact(samples, stamp_ns, fs_hz, channel):
    frame = Frame(samples=samples, stamp_ns=stamp_ns, fs_hz=fs_hz, channel=channel)
    back = decode_frame(encode_frame(frame), expected_fs_hz=fs_hz, expected_channel=channel)
    assert back == frame
    assert back.samples.tobytes() == samples.tobytes()
    assert back.fs_hz == fs_hz  # integer rates come back exactly from the float32 period


@settings(max_examples=50, deadline=None)
@given(fs_hz=st.floats(min_value=1.0, max_value=1e6), n=st.integers(1, 100))
def test_non_integer_rates_come_back_within_float32_precision(fs_hz, n):
    frame = Frame(samples=np.zeros(n, np.float32), stamp_ns=0, fs_hz=fs_hz)
    back = decode_frame(encode_frame(frame), expected_fs_hz=fs_hz)
    assert math.isclose(back.fs_hz, fs_hz, rel_tol=2.5e-7)


def test_message_fields_follow_the_documented_mapping():
    frame = Frame(samples=np.arange(8, dtype=np.float32), stamp_ns=1_500_000_000_123,
                  fs_hz=65536.0, channel='a_py', full_scale_ms2=500.0)
    msg = encode_frame(frame)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1500, 123)
    assert msg.header.frame_id == 'a_py[m/s^2]'
    assert msg.time_increment == pytest.approx(1 / 65536.0, rel=0, abs=0)
    assert msg.scan_time == pytest.approx(8 / 65536.0)
    assert (msg.range_min, msg.range_max) == (-500.0, 500.0)
    assert list(msg.intensities) == []


@settings(max_examples=100, deadline=None)
@given(samples=sample_arrays, where=st.integers(0, 10_000),
       bad=st.sampled_from([np.nan, np.inf, -np.inf]))
def test_every_non_finite_sample_is_rejected_naming_its_index(samples, where, bad):
    samples = samples.copy()
    idx = where % samples.shape[0]
    samples[idx] = bad
    with pytest.raises(FrameError, match=rf'samples\[{idx}\] = .* is not finite'):
        Frame(samples=samples, stamp_ns=0, fs_hz=65536.0)
    msg = encode_frame(Frame(samples=np.zeros_like(samples), stamp_ns=0, fs_hz=65536.0))
    buf = msg.ranges
    buf[idx] = float(bad)
    with pytest.raises(FrameError, match=r'ranges: samples\[\d+\]'):
        decode_frame(msg)


@pytest.mark.parametrize(('field', 'value', 'match'), [
    ('frame_id', 'a_py', r"header.frame_id='a_py' must be '<channel>\[<unit>\]'"),
    ('frame_id', 'a_py[g]', r"unit 'g' is not allowed, expected 'm/s\^2'"),
    ('frame_id', '[m/s^2]', r'must be'),
    ('time_increment', 0.0, r'time_increment=0.0 must be the sample period'),
    ('time_increment', -1e-5, r'time_increment=.* must be the sample period'),
    ('time_increment', float('nan'), r'time_increment=nan'),
    ('scan_time', 1.0, r'scan_time=1.0 s does not match 16 samples at 65536.0 Hz'),
    ('range_max', -1.0, r'symmetric full-scale range'),
    ('range_min', -3.0, r'symmetric full-scale range'),
])
def test_malformed_messages_are_rejected_naming_the_field(field, value, match):
    msg = encode_frame(Frame(samples=np.ones(16, np.float32), stamp_ns=0, fs_hz=65536.0,
                             full_scale_ms2=100.0))
    if field == 'frame_id':
        msg.header.frame_id = value
    else:
        setattr(msg, field, value)
    with pytest.raises(FrameError, match=match):
        decode_frame(msg)


def test_empty_frame_and_foreign_objects_are_rejected():
    msg = encode_frame(Frame(samples=np.ones(4, np.float32), stamp_ns=0, fs_hz=100.0))
    msg.ranges = []
    with pytest.raises(FrameError, match=r'samples has 0 samples, expected 1 to'):
        decode_frame(msg)
    with pytest.raises(FrameError, match=r"not a LaserScan frame: missing field 'header'"):
        decode_frame(object())


def test_sample_rate_and_channel_mismatch_are_rejected():
    msg = encode_frame(Frame(samples=np.ones(4, np.float32), stamp_ns=0, fs_hz=51200.0,
                             channel='gear_x'))
    with pytest.raises(FrameError, match=r'fs=51200.0 Hz, expected 65536.0 Hz'):
        decode_frame(msg, expected_fs_hz=65536.0)
    with pytest.raises(FrameError, match=r"channel 'gear_x', expected 'a_py'"):
        decode_frame(msg, expected_channel='a_py')


@pytest.mark.parametrize(('kwargs', 'match'), [
    ({'samples': np.zeros((2, 2))}, r'samples must be 1-D, got shape \(2, 2\)'),
    ({'samples': np.array(['a'])}, r'samples must be real numbers'),
    ({'samples': np.full(3, 1e4)}, r'exceeds the full-scale range \+/-100.0 m/s\^2'),
    ({'stamp_ns': -1}, r'stamp_ns=-1 must be in \[0, 2\*\*63\)'),
    ({'stamp_ns': 1.5}, r'stamp_ns=1.5 must be an integer'),
    ({'fs_hz': 0.0}, r'fs_hz=0.0 must be in \[1.0, 10000000.0\] Hz'),
    ({'fs_hz': float('inf')}, r'fs_hz=inf must be in'),
    ({'channel': 'bad channel'}, r"channel='bad channel' must be"),
    ({'unit': 'g'}, r"unit='g' is not allowed"),
])
def test_bad_frames_raise_value_errors_naming_the_field(kwargs, match):
    args = {'samples': np.zeros(4, np.float32), 'stamp_ns': 0, 'fs_hz': 65536.0,
            'full_scale_ms2': 100.0, **kwargs}
    with pytest.raises(FrameError, match=match) as info:
        Frame(**args)
    assert isinstance(info.value, ValueError) and isinstance(info.value, GearError)


def test_parse_frame_id_splits_channel_and_unit():
    assert parse_frame_id('pinion_bearing/a_py[m/s^2]') == ('pinion_bearing/a_py', 'm/s^2')


@settings(max_examples=50, deadline=None)
@given(fs_hz=rates, start_ns=st.integers(0, 2**60),
       sizes=st.lists(st.integers(1, 10_000), min_size=1, max_size=30))
def test_stamper_stamps_follow_the_sample_index_exactly(fs_hz, start_ns, sizes):
    stamper = FrameStamper(fs_hz, start_ns)
    checker = ContinuityChecker()
    index = 0
    for i, n in enumerate(sizes):
        frame = stamper.frame(np.zeros(n, np.float32))
        assert frame.stamp_ns == start_ns + round(index * 10**9 / fs_hz)
        assert checker.check(frame) == (Continuity.FIRST if i == 0 else Continuity.CONTIGUOUS)
        index += n


def test_stamps_do_not_drift_over_a_day_at_65536_hz():
    stamper = FrameStamper(65536.0, 0)
    stamper.sample_index = 65536 * 86_400
    assert stamper.frame(np.zeros(1)).stamp_ns == 86_400 * 10**9


def test_checker_classifies_gaps_duplicates_reordering_and_format_changes():
    stamper = FrameStamper(65536.0, 10**15)
    f1, f2 = stamper.frame(np.zeros(100)), stamper.frame(np.zeros(100))
    stamper.sample_index += 37
    f3 = stamper.frame(np.zeros(100))
    checker = ContinuityChecker()
    assert checker.check(f1) is Continuity.FIRST
    assert checker.check(f2) is Continuity.CONTIGUOUS
    assert checker.check(f2) is Continuity.DUPLICATE
    assert checker.check(f3) is Continuity.GAP
    assert checker.missing_samples == 37
    assert checker.check(f1) is Continuity.REORDERED
    other = Frame(samples=np.zeros(100), stamp_ns=f3.stamp_ns, fs_hz=51200.0)
    assert checker.check(other) is Continuity.FORMAT_CHANGE
    checker.reset()
    assert checker.check(f3) is Continuity.FIRST


def test_one_sample_gap_is_detected_at_the_highest_rate():
    stamper = FrameStamper(65536.0, 0)
    checker = ContinuityChecker()
    checker.check(stamper.frame(np.zeros(4096)))
    stamper.sample_index += 1
    assert checker.check(stamper.frame(np.zeros(4096))) is Continuity.GAP
    assert checker.missing_samples == 1


@pytest.mark.parametrize('tolerance', [0.0, 1.0, -0.5])
def test_a_continuity_tolerance_outside_one_sample_is_a_parameter_error(tolerance):
    from gear_msgs_py.errors import GearError, ParameterError

    with pytest.raises(ParameterError, match=rf'tolerance_samples={tolerance} must be in'):
        ContinuityChecker(tolerance)
    assert issubclass(ParameterError, GearError) and issubclass(ParameterError, ValueError)
