"""rosbag2 bags of accelerometer frames, MCAP storage, CDR (no rclpy needed).

Layout
------
A bag is a directory, exactly as ``ros2 bag record -s mcap`` on Jazzy writes it::

    <name>/metadata.yaml        rosbag2 metadata, version 9
    <name>/<name>_0.mcap        MCAP, profile ``ros2``, zstd-compressed chunks

Topics (absolute names, as rosbag2 records them; the replay node publishes them relative to
its namespace):

* ``/vibration/frames``: ``sensor_msgs/msg/LaserScan`` frames (see :mod:`gear_msgs_py.codec`),
  contiguous: frame k+1 starts exactly N_k/fs after frame k. Offered QoS: best effort, volatile,
  keep last :data:`~gear_msgs_py.contract.FRAMES_QUEUE_DEPTH`.
* ``/vibration/metadata``: one ``diagnostic_msgs/msg/DiagnosticStatus`` whose ``values`` hold
  the bag metadata as key/value strings, logged at the first frame's stamp. Offered QoS:
  reliable, transient local, keep last 1, so ``ros2 bag play`` republishes it latched.

The same key/value pairs are stored a second time as an MCAP *metadata record* named
:data:`METADATA_RECORD_NAME` (Foxglove lists it under the file's metadata) and a third time as
``custom_data`` in ``metadata.yaml`` (readable with a text editor and ``rosbag2_py``). The
reader checks that every copy agrees.

What matches rosbag2 Jazzy (``rosbag2_storage_mcap/src/mcap_storage.cpp``,
``rosbag2_storage/src/rosbag2_storage/qos.cpp``): schema encoding ``ros2msg`` with the full
message definition text (dependencies appended after ``MSG:`` separators); channel message
encoding ``cdr``; channel user data ``offered_qos_profiles`` (the YAML list as a string, enum
names as strings since version 9) and ``topic_type_hash`` (RIHS01); a metadata record
``rosbag2`` with key ``serialized_metadata`` holding the bag metadata; log time and publish time
per message; ``metadata.yaml`` fields and order of ``YAML::convert<BagMetadata>::encode``.

Timestamps are integer nanoseconds. Every message's log time is the acquisition time of its
first sample (``header.stamp``), so ``ros2 bag play`` paces the frames at the recording's rate.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import math
import numbers
import os
import shutil
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import numpy as np
import yaml

from gear_msgs_py.codec import (
    MAX_FRAME_SAMPLES,
    Continuity,
    ContinuityChecker,
    Frame,
    FrameStamper,
    decode_frame,
    laser_scan_fields,
)
from gear_msgs_py.contract import FRAMES_QUEUE_DEPTH, FRAMES_TOPIC, METADATA_TOPIC, UNIT
from gear_msgs_py.errors import BagError, FrameError, MetadataError
from gear_msgs_py.metadata import (
    METADATA_STATUS_NAME,
    WRITER_KEYS,
    format_value,
    metadata_text,
    value_of,
)
from gear_msgs_py.validation import real_signal

__all__ = [
    'BAG_FORMAT',
    'FRAMES_BAG_TOPIC',
    'METADATA_BAG_TOPIC',
    'METADATA_RECORD_NAME',
    'BagInfo',
    'RecordedSignal',
    'iter_frames',
    'open_frames_bag',
    'read_frames_bag',
    'write_frames_bag',
]

#: Topic names inside the bag (rosbag2 records fully qualified names).
FRAMES_BAG_TOPIC: Final = '/' + FRAMES_TOPIC
METADATA_BAG_TOPIC: Final = '/' + METADATA_TOPIC
FRAMES_TYPE: Final = 'sensor_msgs/msg/LaserScan'
METADATA_TYPE: Final = 'diagnostic_msgs/msg/DiagnosticStatus'
#: Name of the MCAP metadata record holding the bag metadata.
METADATA_RECORD_NAME: Final = 'gear_monitoring'
#: Value of the ``format`` key: identifies a bag written by this module.
BAG_FORMAT: Final = 'gear_monitoring.frames/1'
#: rosbag2 metadata version written (Jazzy).
ROSBAG2_VERSION: Final = 9
#: Uncompressed MCAP chunk size (rosbag2's ``zstd_small`` preset uses 4 MiB, mcap's default
#: 768 KiB).
_CHUNK_SIZE: Final = 1 << 20
_MCAP_MAGIC: Final = b'\x89MCAP0\r\n'
#: RMW_DURATION_INFINITE as rosbag2 serialises it.
_INFINITE: Final = {'sec': 9223372036, 'nsec': 854775807}


# --------------------------------------------------------------------------------------------
# results
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class BagInfo:
    """What a bag holds, read from its metadata without decoding the frames.

    Attributes
    ----------
    path : pathlib.Path
        The bag directory.
    mcap_path : pathlib.Path
        The MCAP file inside it.
    metadata : dict of str to str
        The bag metadata (all values are strings, see :mod:`gear_msgs_py.metadata`).
    fs_hz : float
        Sample rate in Hz.
    channel : str
        Channel name.
    start_ns : int
        Acquisition time of the first sample, ns.
    n_samples : int
        Total number of samples.
    n_frames : int
        Number of frames.
    frame_size : int
        Samples per frame (the last frame may be shorter).
    """

    path: Path
    mcap_path: Path
    metadata: dict[str, str]
    fs_hz: float
    channel: str
    start_ns: int
    n_samples: int
    n_frames: int
    frame_size: int

    @property
    def duration_s(self) -> float:
        """Duration of the recording N/fs in s."""
        return self.n_samples / self.fs_hz

    def get_float(self, key: str) -> float | None:
        """Return contract key ``key`` as a float (legacy spellings too), ``None`` when absent.

        Raises
        ------
        MetadataError
            When ``key`` is not a numeric key of :data:`gear_msgs_py.metadata.KEYS`, or its
            value is not a number.
        """
        return _get_float(self.metadata, key)


@dataclass(frozen=True)
class RecordedSignal:
    """A whole bag read back: samples, sample rate, metadata and the frames themselves.

    Attributes
    ----------
    samples : numpy.ndarray
        All samples concatenated, float32, m/s^2.
    fs_hz : float
        Sample rate in Hz.
    start_ns : int
        Acquisition time of the first sample, ns.
    channel : str
        Channel name.
    metadata : dict of str to str
        The bag metadata.
    frames : list of Frame
        The frames in recording order.
    path : pathlib.Path
        The bag directory.
    unit : str
        Unit of the samples (``'m/s^2'``).
    """

    samples: np.ndarray
    fs_hz: float
    start_ns: int
    channel: str
    metadata: dict[str, str]
    frames: list[Frame] = field(repr=False)
    path: Path
    unit: str = UNIT

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.samples.shape[0])

    @property
    def duration_s(self) -> float:
        """Duration N/fs in s."""
        return self.n_samples / self.fs_hz

    @property
    def time_s(self) -> np.ndarray:
        """Time of each sample relative to the first one, s (float64)."""
        return np.arange(self.n_samples) / self.fs_hz

    def get_float(self, key: str) -> float | None:
        """Return contract key ``key`` as a float (legacy spellings too), ``None`` when absent.

        Raises
        ------
        MetadataError
            When ``key`` is not a numeric key of :data:`gear_msgs_py.metadata.KEYS`, or its
            value is not a number.
        """
        return _get_float(self.metadata, key)


def _get_float(metadata: Mapping[str, str], key: str) -> float | None:
    value = value_of(metadata, key)
    if value is not None and not isinstance(value, float | int):
        msg = f'metadata {key}={value!r} is not a number'
        raise MetadataError(msg)
    return None if value is None else float(value)


def _validate_metadata(metadata: Mapping[str, object]) -> dict[str, str]:
    out = metadata_text(metadata)
    reserved = sorted(set(out) & WRITER_KEYS)
    if reserved:
        msg = (f'metadata key {reserved[0]!r} is set by the writer from its arguments; '
               f'reserved keys: {sorted(WRITER_KEYS)}')
        raise MetadataError(msg)
    return out


# --------------------------------------------------------------------------------------------
# rosbags typestore: message definitions, hashes, CDR
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Types:
    store: Any
    laser_scan: Any
    header: Any
    time: Any
    status: Any
    key_value: Any


_TYPES: _Types | None = None


def _types() -> _Types:
    global _TYPES  # noqa: PLW0603 - one typestore per process, built lazily (≈ 50 ms)
    if _TYPES is None:
        from rosbags.typesys import Stores, get_typestore

        store = get_typestore(Stores.ROS2_JAZZY)
        t = store.types
        _TYPES = _Types(store, t[FRAMES_TYPE], t['std_msgs/msg/Header'],
                        t['builtin_interfaces/msg/Time'], t[METADATA_TYPE],
                        t['diagnostic_msgs/msg/KeyValue'])
    return _TYPES


def _frame_to_cdr(frame: Frame) -> bytes:
    """Serialise a frame as the LaserScan of :func:`gear_msgs_py.codec.encode_frame`."""
    t = _types()
    f = laser_scan_fields(frame)
    msg = t.laser_scan(
        header=t.header(stamp=t.time(sec=f.sec, nanosec=f.nanosec), frame_id=f.frame_id),
        angle_min=f.angle_min, angle_max=f.angle_max, angle_increment=f.angle_increment,
        time_increment=f.time_increment, scan_time=f.scan_time,
        range_min=f.range_min, range_max=f.range_max, ranges=f.ranges,
        intensities=np.empty(0, dtype=np.float32),
    )
    return bytes(t.store.serialize_cdr(msg, FRAMES_TYPE))


def _metadata_to_cdr(metadata: Mapping[str, str], summary: str, hardware_id: str) -> bytes:
    t = _types()
    msg = t.status(level=t.status.OK, name=METADATA_STATUS_NAME, message=summary,
                   hardware_id=hardware_id,
                   values=[t.key_value(key=k, value=v) for k, v in metadata.items()])
    return bytes(t.store.serialize_cdr(msg, METADATA_TYPE))


def _qos(*, reliable: bool, transient_local: bool, depth: int) -> dict[str, object]:
    """One offered QoS profile as rosbag2 (metadata version 9) serialises it."""
    return {
        'history': 'keep_last',
        'depth': depth,
        'reliability': 'reliable' if reliable else 'best_effort',
        'durability': 'transient_local' if transient_local else 'volatile',
        'deadline': dict(_INFINITE),
        'lifespan': dict(_INFINITE),
        'liveliness': 'automatic',
        'liveliness_lease_duration': dict(_INFINITE),
        'avoid_ros_namespace_conventions': False,
    }


#: Offered QoS per topic (one publisher each).
OFFERED_QOS: Final = {
    FRAMES_BAG_TOPIC: [_qos(reliable=False, transient_local=False, depth=FRAMES_QUEUE_DEPTH)],
    METADATA_BAG_TOPIC: [_qos(reliable=True, transient_local=True, depth=1)],
}


def _library_string() -> str:
    def ver(dist: str) -> str:
        try:
            return importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            return 'unknown'

    return f'gear_msgs_py {ver("gear_msgs_py")}; mcap-python {ver("mcap")}; ' \
           f'rosbags {ver("rosbags")}'


# --------------------------------------------------------------------------------------------
# writing
# --------------------------------------------------------------------------------------------


def write_frames_bag(
    path: str | os.PathLike[str],
    samples: object,
    *,
    fs_hz: float,
    start_ns: int,
    channel: str,
    frame_size: int,
    metadata: Mapping[str, str | int | float],
    overwrite: bool = False,
    progress: Callable[[int, int], None] | None = None,
    full_scale_ms2: float = math.inf,
    summary: str = '',
) -> Path:
    """Write a continuous signal as a rosbag2 MCAP bag of contiguous frames.

    Parameters
    ----------
    path : path-like
        Bag directory to create. Its parent is created if needed.
    samples : array_like
        1-D samples in m/s^2 (stored as float32), all finite.
    fs_hz : float
        Sample rate in Hz.
    start_ns : int
        Acquisition time of the first sample, ns since the epoch.
    channel : str
        Channel name (letters, digits, ``_/.-``).
    frame_size : int
        Samples per frame, 1 to :data:`~gear_msgs_py.codec.MAX_FRAME_SAMPLES`; the last frame
        holds the remainder and may be shorter.
    metadata : mapping
        Bag metadata, e.g. sensor location, tooth counts, nominal rpm, ground truth,
        provenance, keys of :data:`gear_msgs_py.metadata.KEYS` or the caller's own. Values are
        stored as text (:func:`gear_msgs_py.metadata.metadata_text`). The keys of
        :data:`~gear_msgs_py.metadata.WRITER_KEYS` are added by the writer.
    overwrite : bool
        Replace an existing bag at ``path``. Without it an existing path is an error. The new
        bag is written beside it first and swapped in only when complete.
    progress : callable, optional
        Called as ``progress(done, total)`` with the samples written so far, after each
        frame.
    full_scale_ms2 : float
        Full-scale range of the sensor in m/s^2, ``inf`` when unknown.
    summary : str
        One line describing the content; the ``message`` of the metadata status.

    Returns
    -------
    pathlib.Path
        The bag directory.

    Raises
    ------
    BagError
        ``path`` exists (and ``overwrite`` is false) or is not a directory bag, or writing
        failed (nothing is left behind).
    FrameError, MetadataError
        Invalid samples, sample rate, channel, frame size or metadata.
    """
    from mcap.writer import CompressionType, Writer

    path = Path(path)
    data = real_signal(samples, name='samples', dtype=np.float32, error=FrameError)
    if isinstance(frame_size, bool) or not isinstance(frame_size, numbers.Integral):
        msg = f'frame_size={frame_size!r} must be an integer number of samples'
        raise FrameError(msg)
    frame_size = int(frame_size)
    if not 1 <= frame_size <= MAX_FRAME_SAMPLES:
        msg = f'frame_size={frame_size} must be in [1, {MAX_FRAME_SAMPLES}] samples'
        raise FrameError(msg)
    user_meta = _validate_metadata(metadata)
    # Validates fs, start, channel, full scale once, with the codec's messages.
    probe = Frame(samples=data[:1], stamp_ns=start_ns, fs_hz=fs_hz, channel=channel,
                  full_scale_ms2=full_scale_ms2)
    if math.isfinite(full_scale_ms2):
        peak = int(np.argmax(np.abs(data)))
        if abs(float(data[peak])) > full_scale_ms2:
            msg = (f'samples[{peak}] = {data[peak]} m/s^2 exceeds the full-scale range '
                   f'+/-{full_scale_ms2} m/s^2')
            raise FrameError(msg)

    if path.exists() or path.is_symlink():
        if not overwrite:
            msg = f'{path} exists already; pass overwrite=True to replace it'
            raise BagError(msg)
        if not path.is_dir() or path.is_symlink():
            msg = f'{path} exists and is not a bag directory; refusing to replace it'
            raise BagError(msg)
        if any(path.iterdir()) and not (path / 'metadata.yaml').is_file():
            msg = (f'{path} is a non-empty directory without metadata.yaml (not a bag); '
                   f'refusing to replace it')
            raise BagError(msg)

    n = data.shape[0]
    starts = range(0, n, frame_size)
    n_frames = len(starts)
    fs = probe.fs_hz
    full_meta: dict[str, str] = {
        'format': BAG_FORMAT,
        'fs_hz': format_value(fs),
        'channel': channel,
        'unit': UNIT,
        'start_ns': format_value(int(start_ns)),
        'n_samples': format_value(n),
        'frame_size': format_value(frame_size),
        'n_frames': format_value(n_frames),
        'duration_s': format_value(n / fs),
        'full_scale_ms2': format_value(float(full_scale_ms2)),
        'samples_sha256': hashlib.sha256(data.astype('<f4', copy=False).tobytes()).hexdigest(),
        **user_meta,
    }
    if not summary:
        summary = f'{channel}: {n} samples at {fs:g} Hz'

    bag_name = path.name
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f'.{bag_name}.partial-{os.getpid()}'
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    mcap_name = f'{bag_name}_0.mcap'
    try:
        types = _types()
        stamps: list[int] = []
        with (tmp / mcap_name).open('wb') as stream:
            writer = Writer(stream, chunk_size=_CHUNK_SIZE, compression=CompressionType.ZSTD)
            writer.start(profile='ros2', library=_library_string())
            channel_ids = {}
            for topic, typename in ((METADATA_BAG_TOPIC, METADATA_TYPE),
                                    (FRAMES_BAG_TOPIC, FRAMES_TYPE)):
                msgdef, _ = types.store.generate_msgdef(typename, ros_version=2)
                schema_id = writer.register_schema(name=typename, encoding='ros2msg',
                                                   data=msgdef.encode())
                channel_ids[topic] = writer.register_channel(
                    topic=topic, message_encoding='cdr', schema_id=schema_id,
                    metadata={
                        'offered_qos_profiles': yaml.safe_dump(
                            OFFERED_QOS[topic], sort_keys=False, default_flow_style=False),
                        'topic_type_hash': types.store.hash_rihs01(typename),
                    })
            writer.add_message(channel_ids[METADATA_BAG_TOPIC], log_time=start_ns,
                               data=_metadata_to_cdr(full_meta, summary, channel),
                               publish_time=start_ns, sequence=0)
            stamper = FrameStamper(fs, int(start_ns), channel, full_scale_ms2=full_scale_ms2)
            for k, i0 in enumerate(starts):
                frame = stamper.frame(data[i0:i0 + frame_size])
                stamp = frame.stamp_ns
                writer.add_message(channel_ids[FRAMES_BAG_TOPIC], log_time=stamp,
                                   data=_frame_to_cdr(frame), publish_time=stamp, sequence=k)
                stamps.append(stamp)
                if progress is not None:
                    progress(i0 + frame.n_samples, n)
            bag_info = _rosbag2_info(mcap_name, start_ns=int(start_ns), last_ns=stamps[-1],
                                     n_frames=n_frames, custom_data=full_meta)
            writer.add_metadata(METADATA_RECORD_NAME, full_meta)
            writer.add_metadata('rosbag2', {
                'serialized_metadata': yaml.safe_dump(bag_info, sort_keys=False)})
            writer.finish()
        (tmp / 'metadata.yaml').write_text(
            yaml.safe_dump({'rosbag2_bagfile_information': bag_info}, sort_keys=False),
            encoding='utf-8')
        if path.exists():
            shutil.rmtree(path)
        tmp.rename(path)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return path


def _rosbag2_info(mcap_name: str, *, start_ns: int, last_ns: int, n_frames: int,
                  custom_data: Mapping[str, str]) -> dict[str, object]:
    """The ``rosbag2_bagfile_information`` mapping, fields in rosbag2's order."""
    types = _types()
    duration = last_ns - start_ns
    topics = []
    for topic, typename, count in ((METADATA_BAG_TOPIC, METADATA_TYPE, 1),
                                   (FRAMES_BAG_TOPIC, FRAMES_TYPE, n_frames)):
        topics.append({
            'topic_metadata': {
                'name': topic,
                'type': typename,
                'serialization_format': 'cdr',
                'offered_qos_profiles': OFFERED_QOS[topic],
                'type_description_hash': types.store.hash_rihs01(typename),
            },
            'message_count': count,
        })
    return {
        'version': ROSBAG2_VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start_ns},
        'message_count': n_frames + 1,
        'topics_with_message_count': topics,
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [mcap_name],
        'files': [{
            'path': mcap_name,
            'starting_time': {'nanoseconds_since_epoch': start_ns},
            'duration': {'nanoseconds': duration},
            'message_count': n_frames + 1,
        }],
        'custom_data': dict(custom_data),
        'ros_distro': 'jazzy',
    }


# --------------------------------------------------------------------------------------------
# reading
# --------------------------------------------------------------------------------------------


def _resolve_bag(path: str | os.PathLike[str]) -> tuple[Path, dict[str, Any]]:
    """Return the bag directory and its ``rosbag2_bagfile_information``, checked."""
    path = Path(path)
    if path.is_file() and path.suffix == '.mcap' and (path.parent / 'metadata.yaml').is_file():
        path = path.parent
    if not path.exists():
        msg = f'bag {path} does not exist'
        raise BagError(msg)
    if not path.is_dir():
        msg = (f'{path} is not a rosbag2 bag directory (expected a directory holding '
               f'metadata.yaml and an .mcap file)')
        raise BagError(msg)
    meta_path = path / 'metadata.yaml'
    if not meta_path.is_file():
        msg = f'{path} is not a rosbag2 bag: metadata.yaml is missing'
        raise BagError(msg)
    try:
        doc = yaml.safe_load(meta_path.read_text(encoding='utf-8'))
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        msg = f'{meta_path} is corrupt: not valid YAML ({exc})'
        raise BagError(msg) from None
    info = doc.get('rosbag2_bagfile_information') if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        msg = f'{meta_path} is not rosbag2 metadata: no rosbag2_bagfile_information mapping'
        raise BagError(msg)
    storage = info.get('storage_identifier')
    if storage != 'mcap':
        msg = (f'{path}: storage_identifier={storage!r} is not supported; this reader expects '
               f"MCAP bags ('mcap'); convert with `ros2 bag convert`")
        raise BagError(msg)
    if info.get('compression_mode'):
        msg = (f'{path}: rosbag2 file/message compression {info.get("compression_mode")!r} is '
               f'not supported; use MCAP chunk compression')
        raise BagError(msg)
    files = info.get('relative_file_paths') or []
    if len(files) != 1:
        msg = f'{path}: expected exactly one .mcap file in relative_file_paths, got {files!r}'
        raise BagError(msg)
    topics = {t.get('topic_metadata', {}).get('name'): t.get('topic_metadata', {}).get('type')
              for t in info.get('topics_with_message_count') or []}
    if topics.get(FRAMES_BAG_TOPIC) != FRAMES_TYPE:
        msg = (f'{path} is a foreign bag: it has no {FRAMES_BAG_TOPIC} topic of type '
               f'{FRAMES_TYPE} (topics: {topics})')
        raise BagError(msg)
    mcap_path = path / files[0]
    _check_mcap_file(mcap_path)
    return path, info


def _check_mcap_file(mcap_path: Path) -> None:
    if not mcap_path.is_file():
        msg = f'{mcap_path} is missing (listed in metadata.yaml)'
        raise BagError(msg)
    size = mcap_path.stat().st_size
    with mcap_path.open('rb') as f:
        head = f.read(len(_MCAP_MAGIC))
        if head != _MCAP_MAGIC:
            msg = f'{mcap_path} is not an MCAP file (magic bytes {head!r})'
            raise BagError(msg)
        f.seek(max(0, size - len(_MCAP_MAGIC)))
        tail = f.read()
    if tail != _MCAP_MAGIC or size < 2 * len(_MCAP_MAGIC):
        msg = (f'{mcap_path} is truncated: it ends at byte {size} without the MCAP footer '
               f'(the recording was interrupted or the copy is incomplete)')
        raise BagError(msg)


def _mcap_metadata(mcap_path: Path) -> dict[str, dict[str, str]]:
    from mcap.reader import make_reader

    try:
        with mcap_path.open('rb') as f:
            reader = make_reader(f)
            return {rec.name: dict(rec.metadata) for rec in reader.iter_metadata()}
    except Exception as exc:  # noqa: BLE001 - decompressors raise their own types
        msg = f'{mcap_path} is corrupt: cannot read its metadata records ({exc})'
        raise BagError(msg) from None


def _status_values(raw: bytes | memoryview) -> dict[str, str]:
    msg = _types().store.deserialize_cdr(raw, METADATA_TYPE)
    return {kv.key: kv.value for kv in msg.values}


def open_frames_bag(path: str | os.PathLike[str]) -> BagInfo:
    """Check a bag and return its metadata, without decoding the frames.

    Reads ``metadata.yaml``, the MCAP metadata records and the latched metadata message, and
    checks that they agree.

    Raises
    ------
    BagError
        Missing, corrupt, truncated or foreign bag, or inconsistent metadata; the message
        names the file and the problem.
    """
    from rosbags.rosbag2 import Reader

    bag, info = _resolve_bag(path)
    mcap_path = bag / info['relative_file_paths'][0]
    records = _mcap_metadata(mcap_path)
    record = records.get(METADATA_RECORD_NAME)
    topic_meta: dict[str, str] | None = None
    try:
        with Reader(bag) as reader:
            conns = [c for c in reader.connections if c.topic == METADATA_BAG_TOPIC]
            for _conn, _t, raw in reader.messages(connections=conns):
                topic_meta = _status_values(raw)
                break
    except Exception as exc:  # noqa: BLE001 - rosbags, zstd, lz4 and struct all raise their own
        msg = f'{bag} is corrupt: {type(exc).__name__}: {exc}'
        raise BagError(msg) from None
    custom = info.get('custom_data') or None
    copies = {name: m for name, m in (
        (f'MCAP metadata record {METADATA_RECORD_NAME!r}', record),
        (f'{METADATA_BAG_TOPIC} message', topic_meta),
        ('metadata.yaml custom_data', custom)) if m is not None}
    if not copies or (record is None and topic_meta is None):
        msg = (f'{bag} has no gear-monitoring metadata (neither an MCAP metadata record '
               f'{METADATA_RECORD_NAME!r} nor a {METADATA_BAG_TOPIC} message)')
        raise BagError(msg)
    (ref_name, ref), *others = copies.items()
    for name, other in others:
        if {k: str(v) for k, v in other.items()} != ref:
            diff = sorted(k for k in set(ref) | set(other) if ref.get(k) != str(other.get(k)))
            msg = f'{bag}: metadata in {ref_name} and {name} disagree on keys {diff}'
            raise BagError(msg)
    meta = dict(ref)
    try:
        fs_hz = float(meta['fs_hz'])
        start_ns = int(meta['start_ns'])
        n_samples = int(meta['n_samples'])
        n_frames = int(meta['n_frames'])
        frame_size = int(meta['frame_size'])
        channel = meta['channel']
    except KeyError as exc:
        msg = f'{bag}: metadata lacks the key {exc.args[0]!r} (not written by gear_msgs_py.bag?)'
        raise BagError(msg) from None
    except ValueError as exc:
        msg = f'{bag}: malformed metadata value ({exc})'
        raise BagError(msg) from None
    return BagInfo(path=bag, mcap_path=mcap_path, metadata=meta, fs_hz=fs_hz,
                   channel=channel, start_ns=start_ns, n_samples=n_samples, n_frames=n_frames,
                   frame_size=frame_size)


def iter_frames(info: BagInfo, *, start_ns: int | None = None) -> Iterator[Frame]:
    """Yield the frames of an opened bag in recording order, decoded and validated.

    Parameters
    ----------
    info : BagInfo
        From :func:`open_frames_bag`.
    start_ns : int, optional
        Skip frames whose stamp is before this time.

    Raises
    ------
    BagError
        A message cannot be read or decoded (the message names the frame index).
    """
    from rosbags.rosbag2 import Reader

    store = _types().store
    k = -1
    try:
        with Reader(info.path) as reader:
            conns = [c for c in reader.connections if c.topic == FRAMES_BAG_TOPIC]
            for k, (_conn, _t, raw) in enumerate(reader.messages(connections=conns,
                                                                 start=start_ns)):
                try:
                    frame = decode_frame(store.deserialize_cdr(raw, FRAMES_TYPE),
                                         expected_fs_hz=info.fs_hz,
                                         expected_channel=info.channel)
                except FrameError as exc:
                    msg = f'{info.path}: frame {k} is invalid: {exc}'
                    raise BagError(msg) from None
                yield frame
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001 - rosbags, zstd, lz4 and struct all raise their own
        msg = (f'{info.path} is corrupt: reading frame {k + 1} failed '
               f'({type(exc).__name__}: {exc})')
        raise BagError(msg) from None


def read_frames_bag(path: str | os.PathLike[str], *,
                    progress: Callable[[int, int], None] | None = None) -> RecordedSignal:
    """Read a whole frames bag back and check that it is complete and contiguous.

    Parameters
    ----------
    path : path-like
        Bag directory (or the .mcap inside it).
    progress : callable, optional
        Called as ``progress(done, total)`` with the samples read so far, after each frame.

    Returns
    -------
    RecordedSignal

    Raises
    ------
    BagError
        Missing, corrupt, truncated or foreign bag; frames with gaps, duplicates or out of
        order; sample count or checksum different from the metadata. The input is only read.
    """
    info = open_frames_bag(path)
    checker = ContinuityChecker()
    frames: list[Frame] = []
    done = 0
    for k, frame in enumerate(iter_frames(info)):
        state = checker.check(frame)
        expected = Continuity.FIRST if k == 0 else Continuity.CONTIGUOUS
        if state is not expected:
            extra = (f', {checker.missing_samples} samples missing'
                     if state is Continuity.GAP else '')
            msg = (f'{info.path}: frame {k} (stamp {frame.stamp_ns} ns) is '
                   f'{state.value}, expected {expected.value}{extra}')
            raise BagError(msg)
        if k == 0 and frame.stamp_ns != info.start_ns:
            msg = (f'{info.path}: first frame stamp {frame.stamp_ns} ns differs from '
                   f'start_ns={info.start_ns} in the metadata')
            raise BagError(msg)
        frames.append(frame)
        done += frame.n_samples
        if progress is not None:
            progress(done, info.n_samples)
    samples = (np.concatenate([f.samples for f in frames]) if frames
               else np.empty(0, dtype=np.float32))
    if len(frames) != info.n_frames or samples.shape[0] != info.n_samples:
        msg = (f'{info.path} is incomplete: {len(frames)} frames / {samples.shape[0]} samples, '
               f'metadata says {info.n_frames} frames / {info.n_samples} samples')
        raise BagError(msg)
    digest = info.metadata.get('samples_sha256')
    actual = hashlib.sha256(samples.astype('<f4', copy=False).tobytes()).hexdigest()
    if digest and actual != digest:
        msg = f'{info.path} is corrupt: the samples do not match samples_sha256 in the metadata'
        raise BagError(msg)
    return RecordedSignal(samples=samples, fs_hz=info.fs_hz, start_ns=info.start_ns,
                          channel=info.channel, metadata=dict(info.metadata), frames=frames,
                          path=info.path)

