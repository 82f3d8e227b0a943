"""Tests of gear_msgs_py.bag: rosbag2 MCAP layout, both readers, metadata, failure modes."""

from __future__ import annotations

import hashlib
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from gear_msgs_py.bag import (
    FRAMES_BAG_TOPIC,
    METADATA_BAG_TOPIC,
    METADATA_RECORD_NAME,
    open_frames_bag,
    read_frames_bag,
    write_frames_bag,
)
from gear_msgs_py.bag.cdr import frame_to_cdr, typestore
from gear_msgs_py.codec import Continuity, ContinuityChecker, Frame, decode_frame, encode_frame
from gear_msgs_py.errors import BagError, FrameError, MetadataError

FS = 65536.0
START = 1_704_067_200_000_000_000  # 2024-01-01T00:00:00Z
META = {'nominal_rpm': 1500.0, 'teeth_pinion': 16, 'spalled_teeth': (0, 2), 'h': 1,
        'sensor_location': 'pinion bearing pedestal, line of action', 'simulated': True}


def _signal(n: int = 10_000, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).normal(0.0, 3.0, n).astype(np.float32)


@pytest.fixture(scope='module')
def written(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, np.ndarray]:
    x = _signal()
    path = write_frames_bag(tmp_path_factory.mktemp('bags') / 'sample', x, fs_hz=FS,
                            start_ns=START, channel='a_py', frame_size=4096, metadata=META,
                            summary='test signal')
    return path, x


def _tree_digest(path: Path) -> dict[str, str]:
    return {str(p.relative_to(path)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(path.rglob('*')) if p.is_file()}


# -------------------------------------------------------------------------------- round trip


def test_round_trip_returns_the_same_samples_metadata_and_contiguous_frames(written):
    path, x = written
    rec = read_frames_bag(path)
    assert rec.samples.dtype == np.float32
    assert np.array_equal(rec.samples, x)
    assert (rec.fs_hz, rec.start_ns, rec.channel, rec.unit) == (FS, START, 'a_py', 'm/s^2')
    assert [f.n_samples for f in rec.frames] == [4096, 4096, 10_000 - 8192]
    checker = ContinuityChecker()
    states = [checker.check(f) for f in rec.frames]
    assert states == [Continuity.FIRST, Continuity.CONTIGUOUS, Continuity.CONTIGUOUS]
    assert rec.frames[1].stamp_ns == START + round(4096 * 1e9 / FS)
    assert rec.metadata['nominal_rpm'] == '1500.0'
    assert rec.metadata['spalled_teeth'] == '0,2'
    assert rec.metadata['simulated'] == 'true'
    assert rec.metadata['fs_hz'] == '65536.0' and rec.metadata['n_samples'] == '10000'
    assert rec.get_float('nominal_rpm') == 1500.0
    assert rec.duration_s == pytest.approx(10_000 / FS)


def test_bag_directory_has_the_rosbag2_layout(written):
    path, _ = written
    assert sorted(p.name for p in path.iterdir()) == ['metadata.yaml', 'sample_0.mcap']
    info = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    # Field order of rosbag2's YAML::convert<BagMetadata>::encode.
    assert list(info) == ['version', 'storage_identifier', 'duration', 'starting_time',
                          'message_count', 'topics_with_message_count', 'compression_format',
                          'compression_mode', 'relative_file_paths', 'files', 'custom_data',
                          'ros_distro']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['message_count'] == 4 and info['starting_time'] == {
        'nanoseconds_since_epoch': START}
    assert info['duration']['nanoseconds'] == round(8192 * 1e9 / FS)
    topics = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    assert topics[FRAMES_BAG_TOPIC]['message_count'] == 3
    assert topics[METADATA_BAG_TOPIC]['message_count'] == 1
    for t in topics.values():
        md = t['topic_metadata']
        assert md['serialization_format'] == 'cdr'
        assert md['type_description_hash'].startswith('RIHS01_')
        (qos,) = md['offered_qos_profiles']
        assert set(qos) == {'history', 'depth', 'reliability', 'durability', 'deadline',
                            'lifespan', 'liveliness', 'liveliness_lease_duration',
                            'avoid_ros_namespace_conventions'}
    meta_qos = topics[METADATA_BAG_TOPIC]['topic_metadata']['offered_qos_profiles'][0]
    assert (meta_qos['reliability'], meta_qos['durability']) == ('reliable', 'transient_local')
    frames_qos = topics[FRAMES_BAG_TOPIC]['topic_metadata']['offered_qos_profiles'][0]
    assert (frames_qos['reliability'], frames_qos['durability']) == ('best_effort', 'volatile')
    assert info['custom_data']['nominal_rpm'] == '1500.0'


def test_type_hashes_equal_the_installed_jazzy_type_descriptions(written):
    import os
    import sys

    prefixes = [*filter(None, os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)),
                sys.prefix]
    path, _ = written
    info = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    for t in info['topics_with_message_count']:
        pkg, _, name = t['topic_metadata']['type'].split('/')
        found = [Path(p) / 'share' / pkg / 'msg' / f'{name}.json' for p in prefixes]
        desc = json.loads(next(f for f in found if f.is_file()).read_text())
        jazzy_hash = desc['type_hashes'][0]['hash_string']
        assert t['topic_metadata']['type_description_hash'] == jazzy_hash


# ------------------------------------------------------------------ reading with both libraries


def test_the_bag_typestore_is_the_jazzy_store_for_every_type_it_holds(written):
    # Registered from gear_msgs_py's own definitions (the whole Jazzy store costs ~0.1 s of
    # start-up): the schemas, hashes and bytes must be the Jazzy store's.
    from rosbags.typesys import Stores, get_typestore

    from gear_msgs_py.bag.cdr import JAZZY_MSG_DEFINITIONS

    ours, jazzy = typestore().store, get_typestore(Stores.ROS2_JAZZY)
    assert set(JAZZY_MSG_DEFINITIONS) <= set(ours.fielddefs)
    for name in JAZZY_MSG_DEFINITIONS:
        assert ours.fielddefs[name] == jazzy.fielddefs[name], name
        assert ours.hash_rihs01(name) == jazzy.hash_rihs01(name), name
        assert ours.generate_msgdef(name, ros_version=2) == \
            jazzy.generate_msgdef(name, ros_version=2), name
    from rosbags.rosbag2 import Reader

    path, _ = written
    with Reader(path) as reader:
        for conn, _, raw in reader.messages():
            assert bytes(ours.serialize_cdr(ours.deserialize_cdr(raw, conn.msgtype),
                                            conn.msgtype)) == \
                bytes(jazzy.serialize_cdr(jazzy.deserialize_cdr(raw, conn.msgtype),
                                          conn.msgtype)) == bytes(raw)


def test_rosbags_reader_sees_both_topics_with_their_qos_and_counts(written):
    from rosbags.interfaces import QosDurability
    from rosbags.rosbag2 import Reader

    path, _ = written
    with Reader(path) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert conns[FRAMES_BAG_TOPIC].msgtype == 'sensor_msgs/msg/LaserScan'
        assert conns[FRAMES_BAG_TOPIC].msgcount == 3
        qos = conns[METADATA_BAG_TOPIC].ext.offered_qos_profiles[0]
        assert qos.durability == QosDurability.TRANSIENT_LOCAL
        assert reader.start_time == START
        times = [t for _, t, _ in reader.messages()]
    assert times == sorted(times) and times[0] == START


def test_mcap_ros2_decoder_reads_the_same_frames_and_metadata(written):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    path, x = written
    with (path / 'sample_0.mcap').open('rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        laser = schemas['sensor_msgs/msg/LaserScan']
        assert laser.encoding == 'ros2msg'
        text = laser.data.decode()
        assert text.startswith('std_msgs/Header header\n') and 'MSG: std_msgs/Header' in text
        assert 'MSG: builtin_interfaces/Time' in text
        channels = {c.topic: c for c in summary.channels.values()}
        qos = yaml.safe_load(channels[METADATA_BAG_TOPIC].metadata['offered_qos_profiles'])
        assert qos[0]['durability'] == 'transient_local'
        assert channels[FRAMES_BAG_TOPIC].metadata['topic_type_hash'].startswith('RIHS01_')
        assert {c.compression for c in summary.chunk_indexes} == {'zstd'}
        ranges, status = [], None
        for _schema, channel, message, decoded in reader.iter_decoded_messages():
            if channel.topic == FRAMES_BAG_TOPIC:
                assert message.log_time == message.publish_time
                assert message.log_time == decoded.header.stamp.sec * 10**9 + \
                    decoded.header.stamp.nanosec
                assert decoded.header.frame_id == 'a_py[m/s^2]'
                assert decoded.time_increment == pytest.approx(1 / FS, rel=1e-7)
                ranges.append(np.asarray(decoded.ranges, dtype=np.float32))
            else:
                status = decoded
        records = {r.name: r.metadata for r in reader.iter_metadata()}
    assert np.array_equal(np.concatenate(ranges), x)
    values = {kv.key: kv.value for kv in status.values}
    assert status.level == 0 and status.message == 'test signal'
    assert values == records[METADATA_RECORD_NAME]
    assert values['h'] == '1'
    rosbag2_meta = yaml.safe_load(records['rosbag2']['serialized_metadata'])
    on_disk = yaml.safe_load((path / 'metadata.yaml').read_text())
    assert rosbag2_meta == on_disk['rosbag2_bagfile_information']


def test_frame_cdr_is_what_rclpy_serialises_for_the_codec_laserscan(written):
    from rclpy.serialization import deserialize_message, serialize_message
    from rosbags.rosbag2 import Reader
    from sensor_msgs.msg import LaserScan

    path, _ = written
    store = typestore().store
    with Reader(path) as reader:
        conns = [c for c in reader.connections if c.topic == FRAMES_BAG_TOPIC]
        raw = next(raw for _, _, raw in reader.messages(connections=conns))
    frame = decode_frame(deserialize_message(raw, LaserScan))  # rclpy reads our bytes
    assert frame == decode_frame(store.deserialize_cdr(raw, 'sensor_msgs/msg/LaserScan'))
    # ...and rosbags reads rclpy's bytes of the codec's message to the same frame.
    again = store.deserialize_cdr(serialize_message(encode_frame(frame)),
                                  'sensor_msgs/msg/LaserScan')
    assert decode_frame(again) == frame


def test_open_frames_bag_reports_the_metadata_without_decoding_frames(written):
    path, _ = written
    info = open_frames_bag(path / 'sample_0.mcap')  # the .mcap path is accepted too
    assert (info.path, info.n_frames, info.n_samples, info.frame_size) == (path, 3, 10_000, 4096)
    assert info.duration_s == pytest.approx(10_000 / FS)
    assert info.get_float('teeth_gear') is None  # a key of the contract this bag leaves out


# -------------------------------------------------------------------------------- writing


def test_writing_to_an_existing_path_refuses_unless_overwrite(tmp_path):
    x = _signal(1000)
    path = write_frames_bag(tmp_path / 'b', x, fs_hz=FS, start_ns=START, channel='a_py',
                            frame_size=256, metadata={})
    before = _tree_digest(path)
    with pytest.raises(BagError, match='exists already; pass overwrite=True'):
        write_frames_bag(path, x[:10], fs_hz=FS, start_ns=START, channel='a_py',
                         frame_size=256, metadata={})
    assert _tree_digest(path) == before
    write_frames_bag(path, x[:500], fs_hz=FS, start_ns=START, channel='a_py', frame_size=256,
                     metadata={}, overwrite=True)
    assert read_frames_bag(path).n_samples == 500
    assert [p.name for p in tmp_path.iterdir()] == ['b']  # no partial directory left


def test_overwrite_never_replaces_something_that_is_not_a_bag(tmp_path):
    (tmp_path / 'data.csv').write_text('1,2\n')
    (tmp_path / 'dir').mkdir()
    (tmp_path / 'dir' / 'keep.txt').write_text('keep')
    for target in ('data.csv', 'dir'):
        with pytest.raises(BagError, match='refusing to replace it'):
            write_frames_bag(tmp_path / target, _signal(10), fs_hz=FS, start_ns=START,
                             channel='a_py', frame_size=4, metadata={}, overwrite=True)
    assert (tmp_path / 'data.csv').read_text() == '1,2\n'
    assert (tmp_path / 'dir' / 'keep.txt').read_text() == 'keep'


def test_invalid_input_is_rejected_before_anything_is_written(tmp_path):
    x = _signal(100)
    x[7] = np.nan
    with pytest.raises(FrameError, match=r'samples\[7\] = nan is not finite'):
        write_frames_bag(tmp_path / 'b', x, fs_hz=FS, start_ns=START, channel='a_py',
                         frame_size=10, metadata={})
    with pytest.raises(FrameError, match='frame_size=0 must be in'):
        write_frames_bag(tmp_path / 'b', _signal(10), fs_hz=FS, start_ns=START,
                         channel='a_py', frame_size=0, metadata={})
    with pytest.raises(FrameError, match='fs_hz=-1.0 must be in'):
        write_frames_bag(tmp_path / 'b', _signal(10), fs_hz=-1.0, start_ns=START,
                         channel='a_py', frame_size=4, metadata={})
    with pytest.raises(FrameError, match='channel=.*must be a non-empty name'):
        write_frames_bag(tmp_path / 'b', _signal(10), fs_hz=FS, start_ns=START,
                         channel='a py', frame_size=4, metadata={})
    with pytest.raises(FrameError, match='exceeds the full-scale range'):
        write_frames_bag(tmp_path / 'b', _signal(10) + 100, fs_hz=FS, start_ns=START,
                         channel='a_py', frame_size=4, metadata={}, full_scale_ms2=50.0)
    with pytest.raises(MetadataError, match="'fs_hz' is set by the writer"):
        write_frames_bag(tmp_path / 'b', _signal(10), fs_hz=FS, start_ns=START,
                         channel='a_py', frame_size=4, metadata={'fs_hz': 1.0})
    with pytest.raises(MetadataError, match=r"metadata\['x'\] = .* has type dict"):
        write_frames_bag(tmp_path / 'b', _signal(10), fs_hz=FS, start_ns=START,
                         channel='a_py', frame_size=4, metadata={'x': {}})
    assert list(tmp_path.iterdir()) == []


def test_a_frame_size_longer_than_the_signal_gives_one_frame(tmp_path):
    path = write_frames_bag(tmp_path / 'b', _signal(100), fs_hz=12800.0, start_ns=0,
                            channel='a1', frame_size=4096, metadata={})
    rec = read_frames_bag(path)
    assert len(rec.frames) == 1 and rec.frames[0].n_samples == 100 and rec.fs_hz == 12800.0


def test_writing_and_reading_report_their_progress_in_samples_up_to_the_total(tmp_path):
    written, read = [], []
    path = write_frames_bag(tmp_path / 'b', _signal(10_000), fs_hz=FS, start_ns=0,
                            channel='a_py', frame_size=4096, metadata={},
                            progress=lambda done, total: written.append((done, total)))
    read_frames_bag(path, progress=lambda done, total: read.append((done, total)))
    assert written == read == [(4096, 10_000), (8192, 10_000), (10_000, 10_000)]


# ----------------------------------------------------------------------- failure modes


def test_missing_paths_and_non_bags_fail_with_a_clear_message(tmp_path):
    with pytest.raises(BagError, match='does not exist'):
        read_frames_bag(tmp_path / 'nope')
    (tmp_path / 'file.txt').write_text('x')
    with pytest.raises(BagError, match='is not a rosbag2 bag directory'):
        read_frames_bag(tmp_path / 'file.txt')
    (tmp_path / 'empty').mkdir()
    with pytest.raises(BagError, match='metadata.yaml is missing'):
        read_frames_bag(tmp_path / 'empty')
    (tmp_path / 'empty' / 'metadata.yaml').write_text('{{{: not yaml')
    with pytest.raises(BagError, match='not valid YAML'):
        read_frames_bag(tmp_path / 'empty')


def test_a_bag_error_is_an_oserror_for_callers_that_catch_those(tmp_path):
    with pytest.raises(OSError):
        read_frames_bag(tmp_path / 'nope')


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def test_truncated_mcap_is_reported_as_truncated_and_left_untouched(written, tmp_path):
    path = _copy(written[0], tmp_path / 'cut')
    mcap = path / 'sample_0.mcap'
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    before = _tree_digest(path)
    with pytest.raises(BagError, match='is truncated: it ends at byte'):
        read_frames_bag(path)
    assert _tree_digest(path) == before


def test_corrupt_chunk_is_reported_as_corrupt(written, tmp_path):
    path = _copy(written[0], tmp_path / 'bad')
    mcap = path / 'sample_0.mcap'
    data = bytearray(mcap.read_bytes())
    mid = len(data) // 3
    data[mid:mid + 64] = bytes(64)
    mcap.write_bytes(bytes(data))
    with pytest.raises(BagError, match='corrupt'):
        read_frames_bag(path)


def test_not_an_mcap_file_is_named(written, tmp_path):
    path = _copy(written[0], tmp_path / 'foreign')
    (path / 'sample_0.mcap').write_bytes(b'SQLite format 3\x00' + bytes(100))
    with pytest.raises(BagError, match='is not an MCAP file'):
        read_frames_bag(path)


def test_sqlite3_bag_is_refused_as_unsupported_storage(written, tmp_path):
    path = _copy(written[0], tmp_path / 'sqlite')
    meta = path / 'metadata.yaml'
    meta.write_text(meta.read_text().replace('storage_identifier: mcap',
                                             'storage_identifier: sqlite3'))
    with pytest.raises(BagError, match="storage_identifier='sqlite3' is not supported"):
        read_frames_bag(path)


def test_foreign_bag_without_frames_topic_is_refused(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    msg = store.types['std_msgs/msg/String'](data='hello')
    with Writer(tmp_path / 'chatter', version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection('/chatter', 'std_msgs/msg/String', typestore=store)
        writer.write(conn, 1, store.serialize_cdr(msg, 'std_msgs/msg/String'))
    with pytest.raises(BagError, match=r"foreign bag: it has no /vibration/frames topic.*"
                                       r"'/chatter': 'std_msgs/msg/String'"):
        read_frames_bag(tmp_path / 'chatter')


def test_edited_metadata_that_disagrees_between_copies_is_refused(written, tmp_path):
    path = _copy(written[0], tmp_path / 'edited')
    meta = path / 'metadata.yaml'
    meta.write_text(meta.read_text().replace("nominal_rpm: '1500.0'", "nominal_rpm: '3000.0'"))
    with pytest.raises(BagError, match=r"disagree on keys \['nominal_rpm'\]"):
        read_frames_bag(path)


def _rewrite_without_frame(src: Path, dst: Path, drop: int) -> None:
    """Copy a bag, leaving out the frame with the given index (a dropped message)."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    shutil.copytree(src, dst)
    mcap = dst / f'{src.name}_0.mcap'
    mcap.rename(dst / f'{dst.name}_0.mcap')
    meta = dst / 'metadata.yaml'
    meta.write_text(meta.read_text().replace(f'{src.name}_0.mcap', f'{dst.name}_0.mcap'))
    with (src / f'{src.name}_0.mcap').open('rb') as fin, \
            (dst / f'{dst.name}_0.mcap').open('wb') as fout:
        reader = make_reader(fin)
        summary = reader.get_summary()
        writer = Writer(fout)
        writer.start(profile='ros2', library='test')
        for s in summary.schemas.values():
            writer.register_schema(s.name, s.encoding, s.data)
        for c in summary.channels.values():
            writer.register_channel(c.topic, c.message_encoding, c.schema_id, c.metadata)
        k = -1
        for _s, channel, message in reader.iter_messages():
            if channel.topic == FRAMES_BAG_TOPIC:
                k += 1
                if k == drop:
                    continue
            writer.add_message(channel.id, message.log_time, message.data,
                               message.publish_time, message.sequence)
        for rec in reader.iter_metadata():
            writer.add_metadata(rec.name, rec.metadata)
        writer.finish()


def test_a_dropped_frame_is_reported_as_a_gap(written, tmp_path):
    _rewrite_without_frame(written[0], tmp_path / 'gap', drop=1)
    with pytest.raises(BagError, match=r'frame 1 .* is gap, expected contiguous, '
                                       r'4096 samples missing'):
        read_frames_bag(tmp_path / 'gap')


def test_a_missing_last_frame_is_reported_as_incomplete(written, tmp_path):
    _rewrite_without_frame(written[0], tmp_path / 'short', drop=2)
    with pytest.raises(BagError, match=r'is incomplete: 2 frames / 8192 samples, metadata says '
                                       r'3 frames / 10000 samples'):
        read_frames_bag(tmp_path / 'short')


def test_frames_decode_with_the_contract_codec(written):
    rec = read_frames_bag(written[0])
    assert all(isinstance(f, Frame) and f.unit == 'm/s^2' and math.isinf(f.full_scale_ms2)
               for f in rec.frames)


@pytest.mark.parametrize('full_scale', [math.inf, 50.0])
def test_the_bag_and_the_live_codec_put_the_same_bytes_on_the_wire(full_scale):
    from rclpy.serialization import serialize_message

    frame = Frame(samples=_signal(1000), stamp_ns=START + 123, fs_hz=51200.0, channel='a_py',
                  full_scale_ms2=full_scale)
    assert frame_to_cdr(frame) == bytes(serialize_message(encode_frame(frame)))
