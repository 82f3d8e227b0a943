"""What reading a bag returns: :class:`BagInfo` (metadata only) and :class:`RecordedSignal`."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gear_msgs_py.codec import Frame
from gear_msgs_py.contract import UNIT
from gear_msgs_py.errors import MetadataError
from gear_msgs_py.metadata import value_of

__all__ = ['BagInfo', 'RecordedSignal', 'metadata_float']


class _MetadataReader:
    """Typed access to the ``metadata`` text of a bag."""

    metadata: dict[str, str]

    def get_float(self, key: str) -> float | None:
        """Return contract key ``key`` as a float (legacy spellings too), ``None`` when absent.

        Raises
        ------
        MetadataError
            When ``key`` is not a numeric key of :data:`gear_msgs_py.metadata.KEYS`, or its
            value is not a number.
        """
        return metadata_float(self.metadata, key)


@dataclass(frozen=True)
class BagInfo(_MetadataReader):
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


@dataclass(frozen=True)
class RecordedSignal(_MetadataReader):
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


def metadata_float(metadata: Mapping[str, str], key: str) -> float | None:
    """Contract key ``key`` as a float (legacy spellings too), ``None`` when absent."""
    value = value_of(metadata, key)
    if value is not None and not isinstance(value, float | int):
        msg = f'metadata {key}={value!r} is not a number'
        raise MetadataError(msg)
    return None if value is None else float(value)
