"""Reading a frames bag: check the layout and the metadata copies, decode, verify."""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from gear_msgs_py.bag.cdr import laser_scan_from_cdr, status_values
from gear_msgs_py.bag.layout import (
    FRAMES_BAG_TOPIC,
    FRAMES_TYPE,
    MCAP_MAGIC,
    METADATA_BAG_TOPIC,
    METADATA_RECORD_NAME,
)
from gear_msgs_py.bag.results import BagInfo, RecordedSignal
from gear_msgs_py.codec import Continuity, ContinuityChecker, Frame, decode_frame
from gear_msgs_py.errors import BagError, FrameError
from gear_msgs_py.yaml_io import safe_load

__all__ = ['iter_frames', 'open_frames_bag', 'read_frames_bag']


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
        doc = safe_load(meta_path.read_text(encoding='utf-8'))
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
        head = f.read(len(MCAP_MAGIC))
        if head != MCAP_MAGIC:
            msg = f'{mcap_path} is not an MCAP file (magic bytes {head!r})'
            raise BagError(msg)
        f.seek(max(0, size - len(MCAP_MAGIC)))
        tail = f.read()
    if tail != MCAP_MAGIC or size < 2 * len(MCAP_MAGIC):
        msg = (f'{mcap_path} is truncated: it ends at byte {size} without the MCAP footer '
               f'(the recording was interrupted or the copy is incomplete)')
        raise BagError(msg)


def _mcap_metadata(mcap_path: Path) -> tuple[dict[str, dict[str, str]], dict[str, str] | None]:
    """The MCAP metadata records, and the values of the first metadata message (or None).

    Read with the ``mcap`` reader (its chunk index finds the message without reading the
    frames).
    """
    from mcap.reader import make_reader

    with mcap_path.open('rb') as f:  # one reader: the summary is parsed once
        try:
            reader = make_reader(f)
            records = {rec.name: dict(rec.metadata) for rec in reader.iter_metadata()}
        except Exception as exc:  # noqa: BLE001 - decompressors raise their own types
            msg = f'{mcap_path} is corrupt: cannot read its metadata records ({exc})'
            raise BagError(msg) from None
        try:
            for _schema, _channel, message in reader.iter_messages(topics=[METADATA_BAG_TOPIC]):
                return records, status_values(message.data)
        except Exception as exc:  # noqa: BLE001 - mcap, zstd, lz4 and struct all raise their own
            msg = f'{mcap_path.parent} is corrupt: {type(exc).__name__}: {exc}'
            raise BagError(msg) from None
    return records, None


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
    bag, info = _resolve_bag(path)
    mcap_path = bag / info['relative_file_paths'][0]
    records, topic_meta = _mcap_metadata(mcap_path)
    record = records.get(METADATA_RECORD_NAME)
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
    from mcap.reader import make_reader

    k = -1
    try:
        with info.mcap_path.open('rb') as stream:
            reader = make_reader(stream)
            messages = reader.iter_messages(topics=[FRAMES_BAG_TOPIC], start_time=start_ns,
                                            log_time_order=True)
            for k, (_schema, _channel, message) in enumerate(messages):
                try:
                    frame = decode_frame(laser_scan_from_cdr(message.data),
                                         expected_fs_hz=info.fs_hz,
                                         expected_channel=info.channel)
                except FrameError as exc:
                    msg = f'{info.path}: frame {k} is invalid: {exc}'
                    raise BagError(msg) from None
                yield frame
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001 - mcap, zstd, lz4 and struct all raise their own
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
