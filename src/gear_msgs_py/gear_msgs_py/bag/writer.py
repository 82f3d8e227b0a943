"""Writing a continuous signal as a rosbag2 MCAP bag of contiguous frames."""

from __future__ import annotations

import hashlib
import importlib.metadata
import math
import numbers
import os
import shutil
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from gear_msgs_py import yaml_io
from gear_msgs_py.bag.cdr import SCHEMAS, frame_to_cdr, metadata_to_cdr
from gear_msgs_py.bag.layout import (
    BAG_FORMAT,
    CHUNK_SIZE,
    FRAMES_BAG_TOPIC,
    FRAMES_TYPE,
    METADATA_BAG_TOPIC,
    METADATA_RECORD_NAME,
    METADATA_TYPE,
    OFFERED_QOS,
    ROSBAG2_VERSION,
)
from gear_msgs_py.codec import MAX_FRAME_SAMPLES, Frame, FrameStamper, check_full_scale
from gear_msgs_py.contract import UNIT
from gear_msgs_py.errors import BagError, FrameError, MetadataError
from gear_msgs_py.metadata import WRITER_KEYS, format_value, metadata_text
from gear_msgs_py.validation import real_signal

__all__ = ['write_frames_bag']


def _validate_metadata(metadata: Mapping[str, object]) -> dict[str, str]:
    out = metadata_text(metadata)
    reserved = sorted(set(out) & WRITER_KEYS)
    if reserved:
        msg = (f'metadata key {reserved[0]!r} is set by the writer from its arguments; '
               f'reserved keys: {sorted(WRITER_KEYS)}')
        raise MetadataError(msg)
    return out


def _library_string() -> str:
    def ver(dist: str) -> str:
        try:
            return importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            return 'unknown'

    # The MCAP header names the writer: this package and the mcap library (the CDR is this
    # package's own, gear_msgs_py.bag.cdr).
    return f'gear_msgs_py {ver("gear_msgs_py")}; mcap-python {ver("mcap")}'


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
    check_full_scale(data, full_scale_ms2)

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
        stamps: list[int] = []
        with (tmp / mcap_name).open('wb') as stream:
            writer = Writer(stream, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
            writer.start(profile='ros2', library=_library_string())
            channel_ids = {}
            for topic, typename in ((METADATA_BAG_TOPIC, METADATA_TYPE),
                                    (FRAMES_BAG_TOPIC, FRAMES_TYPE)):
                schema_id = writer.register_schema(name=typename, encoding='ros2msg',
                                                   data=SCHEMAS[typename].msgdef.encode())
                channel_ids[topic] = writer.register_channel(
                    topic=topic, message_encoding='cdr', schema_id=schema_id,
                    metadata={
                        'offered_qos_profiles': yaml_io.safe_dump(
                            OFFERED_QOS[topic], sort_keys=False, default_flow_style=False),
                        'topic_type_hash': SCHEMAS[typename].rihs01,
                    })
            writer.add_message(channel_ids[METADATA_BAG_TOPIC], log_time=start_ns,
                               data=metadata_to_cdr(full_meta, summary, channel),
                               publish_time=start_ns, sequence=0)
            stamper = FrameStamper(fs, int(start_ns), channel, full_scale_ms2=full_scale_ms2)
            for k, i0 in enumerate(starts):
                frame = stamper.frame(data[i0:i0 + frame_size])
                stamp = frame.stamp_ns
                writer.add_message(channel_ids[FRAMES_BAG_TOPIC], log_time=stamp,
                                   data=frame_to_cdr(frame), publish_time=stamp, sequence=k)
                stamps.append(stamp)
                if progress is not None:
                    progress(i0 + frame.n_samples, n)
            bag_info = rosbag2_info(mcap_name, start_ns=int(start_ns), last_ns=stamps[-1],
                                     n_frames=n_frames, custom_data=full_meta)
            writer.add_metadata(METADATA_RECORD_NAME, full_meta)
            writer.add_metadata('rosbag2', {
                'serialized_metadata': yaml_io.safe_dump(bag_info, sort_keys=False)})
            writer.finish()
        (tmp / 'metadata.yaml').write_text(
            yaml_io.safe_dump({'rosbag2_bagfile_information': bag_info}, sort_keys=False),
            encoding='utf-8')
        if path.exists():
            shutil.rmtree(path)
        tmp.rename(path)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return path


def rosbag2_info(mcap_name: str, *, start_ns: int, last_ns: int, n_frames: int,
                  custom_data: Mapping[str, str]) -> dict[str, object]:
    """The ``rosbag2_bagfile_information`` mapping, fields in rosbag2's order."""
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
                'type_description_hash': SCHEMAS[typename].rihs01,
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
