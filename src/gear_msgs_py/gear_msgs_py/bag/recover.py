"""Salvage the frames of a bag whose writer was killed (``kill -9``, power loss).

:func:`~gear_msgs_py.bag.writer.write_frames_bag` writes into a hidden directory
``.<name>.partial-<pid>`` beside the target and renames it into place only when the bag is
complete, so the target is never a half-written bag: after SIGINT or SIGTERM the writer
removes the partial directory; after ``kill -9`` it stays. Its MCAP then lacks the summary
and footer, and its last chunk may be cut, but every chunk before it is complete (MCAP writes
whole zstd chunks of :data:`~gear_msgs_py.bag.layout.CHUNK_SIZE`).
:func:`recover_partial_bag` reads those complete chunks with a streaming reader that needs no
summary, keeps the contiguous frames from the first, and writes them as a proper bag with the
metadata of the partial one.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from gear_msgs_py.bag.cdr import laser_scan_from_cdr, status_values
from gear_msgs_py.bag.layout import FRAMES_BAG_TOPIC, METADATA_BAG_TOPIC
from gear_msgs_py.codec import Continuity, ContinuityChecker, Frame, decode_frame
from gear_msgs_py.errors import BagError, FrameError
from gear_msgs_py.metadata import WRITER_KEYS

__all__ = ['find_partial_bags', 'recover_partial_bag']


def find_partial_bags(directory: str | os.PathLike[str]) -> list[Path]:
    """Partial bags left in ``directory`` by killed writers (``.<name>.partial-<pid>``)."""
    return sorted(p for p in Path(directory).glob('.*.partial-*') if p.is_dir())


def _salvage(mcap_path: Path) -> tuple[dict[str, str], list[Frame]]:
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    channels: dict[int, str] = {}
    metadata: dict[str, str] | None = None
    frames: list[Frame] = []
    checker = ContinuityChecker()
    with mcap_path.open('rb') as stream:
        reader = StreamReader(stream, skip_magic=False, emit_chunks=False)
        try:
            for record in reader.records:
                if isinstance(record, Schema):
                    continue
                if isinstance(record, Channel):
                    channels[record.id] = record.topic
                elif isinstance(record, Message):
                    topic = channels.get(record.channel_id)
                    if topic == METADATA_BAG_TOPIC and metadata is None:
                        metadata = status_values(record.data)
                    elif topic == FRAMES_BAG_TOPIC:
                        frame = decode_frame(laser_scan_from_cdr(record.data))
                        if checker.check(frame) not in (Continuity.FIRST,
                                                        Continuity.CONTIGUOUS):
                            break  # keep the contiguous run from the first frame
                        frames.append(frame)
        except FrameError as exc:
            msg = f'{mcap_path}: a frame of the partial bag is invalid: {exc}'
            raise BagError(msg) from None
        except Exception:  # noqa: BLE001 - the cut end of a killed writer's last chunk
            pass  # (EndOfFile, a zstd or CRC error): everything before it is kept
    if metadata is None:
        msg = f'{mcap_path}: no metadata message survived; nothing to recover'
        raise BagError(msg)
    if not frames:
        msg = f'{mcap_path}: no complete frame survived; nothing to recover'
        raise BagError(msg)
    return metadata, frames


def recover_partial_bag(partial: str | os.PathLike[str], dest: str | os.PathLike[str], *,
                        overwrite: bool = False) -> Path:
    """Write the frames that survive in a killed writer's partial bag as a complete bag.

    Parameters
    ----------
    partial : path-like
        The ``.<name>.partial-<pid>`` directory (or the ``.mcap`` inside it).
    dest : path-like
        Bag directory to create.
    overwrite : bool
        Replace an existing bag at ``dest``.

    Returns
    -------
    pathlib.Path
        ``dest``; its metadata is the partial bag's, with ``recovered_from`` and the sample
        count of what survived.

    Raises
    ------
    BagError
        Nothing readable survived, or ``dest`` exists.
    """
    from gear_msgs_py.bag.writer import write_frames_bag

    partial = Path(partial)
    mcaps = [partial] if partial.suffix == '.mcap' else sorted(partial.glob('*.mcap'))
    if not mcaps:
        msg = f'{partial}: no .mcap file to recover from'
        raise BagError(msg)
    metadata, frames = _salvage(mcaps[0])
    user = {k: v for k, v in metadata.items() if k not in WRITER_KEYS}
    user['recovered_from'] = str(partial)
    first = frames[0]
    samples = np.concatenate([f.samples for f in frames])
    return write_frames_bag(dest, samples, fs_hz=first.fs_hz, start_ns=first.stamp_ns,
                            channel=first.channel, frame_size=max(f.n_samples for f in frames),
                            metadata=user, overwrite=overwrite,
                            full_scale_ms2=first.full_scale_ms2,
                            summary=f'recovered from {partial.name}: {samples.shape[0]} samples')
