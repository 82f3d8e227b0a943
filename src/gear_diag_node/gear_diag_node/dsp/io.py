"""Read a diagnosis input: a rosbag2 MCAP bag, ``.npy``, ``.csv`` or ``.wav``.

Plain files go through :func:`gear_msgs_py.recording.load_recording` (the loader every tool of
the suite shares), bags through :func:`gear_msgs_py.bag.read_frames_bag`. For bags the sample
rate comes from the frames, the pinion speed and tooth counts from the bag metadata (the keys
of :mod:`gear_msgs_py.metadata`, see :data:`METADATA_KEYS`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gear_diag_node.dsp.errors import InputSignalError, MissingSampleRateError
from gear_msgs_py import metadata as keys
from gear_msgs_py.errors import MetadataError

__all__ = ['METADATA_KEYS', 'LoadedSignal', 'is_bag', 'load_signal', 'settings_from_metadata']

#: DiagnosisConfig field -> metadata key of the contract (:data:`gear_msgs_py.metadata.KEYS`,
#: which also lists the legacy spellings still read).
METADATA_KEYS: dict[str, str] = {
    'rpm': keys.NOMINAL_RPM,
    'teeth_pinion': keys.TEETH_PINION,
    'teeth_gear': keys.TEETH_GEAR,
}


@dataclass(frozen=True, eq=False)
class LoadedSignal:
    """Samples and what the file says about them.

    Attributes
    ----------
    samples : numpy.ndarray
        1-D float64, m/s^2.
    fs_hz : float or None
        Sample rate from the file (bag, WAV, or the ``fs_hz`` given for the others).
    source : pathlib.Path
        The input.
    kind : str
        ``'bag'``, ``'npy'``, ``'csv'`` or ``'wav'``.
    settings : dict
        ``rpm``, ``teeth_pinion``, ``teeth_gear`` found in the bag metadata.
    metadata : dict of str to str
        The whole bag metadata (empty for plain files).

    """

    samples: np.ndarray
    fs_hz: float | None
    source: Path
    kind: str
    settings: dict[str, float | int] = field(default_factory=dict)
    metadata: dict[str, str] = field(default_factory=dict)


def is_bag(path: Path) -> bool:
    """Tell a rosbag2 directory (``metadata.yaml`` or ``.mcap`` inside) or ``.mcap`` file."""
    if path.is_dir():
        return (path / 'metadata.yaml').is_file() or any(path.glob('*.mcap'))
    return path.suffix.lower() == '.mcap'


def settings_from_metadata(metadata: Mapping[str, str],
                           path: Path | str) -> dict[str, float | int]:
    """``rpm``, ``teeth_pinion``, ``teeth_gear`` from measurement metadata (see METADATA_KEYS).

    Raises
    ------
    InputSignalError
        Naming ``path`` and the key, when a value is not a number of the key's kind.
    """
    out: dict[str, float | int] = {}
    for name, key in METADATA_KEYS.items():
        try:
            value = keys.value_of(metadata, key)
        except MetadataError as exc:
            msg = f'{path}: {exc}'
            raise InputSignalError(msg) from None
        if value is not None:
            assert isinstance(value, int | float)
            out[name] = value
    return out


def load_signal(path: str | Path, *, fs_hz: float | None = None,
                column: str | int | None = None) -> LoadedSignal:
    """Load one channel for :func:`~gear_diag_node.dsp.pipeline.diagnose`.

    Parameters
    ----------
    path : str or pathlib.Path
        Bag directory or ``.mcap``, ``.npy``, ``.csv``/``.txt``, ``.wav`` (``.mat`` too).
    fs_hz : float, optional
        Sample rate, Hz: required for ``.npy`` and ``.csv``; for bags and WAV files it
        overrides the file's rate only if they agree (a mismatch is an error).
    column : str or int, optional
        Column or channel of a multi-column file.

    Returns
    -------
    LoadedSignal

    Raises
    ------
    InputSignalError
        Naming the file and the problem: missing, unknown type, unreadable.
    MissingSampleRateError
        A ``.npy`` or ``.csv`` file without ``fs_hz``.

    """
    p = Path(path)
    if not p.exists():
        msg = f'{p}: no such file or directory'
        raise InputSignalError(msg)
    if is_bag(p):
        from gear_msgs_py.bag import read_frames_bag
        from gear_msgs_py.errors import GearError

        try:
            rec = read_frames_bag(p)
        except (GearError, OSError, ValueError) as exc:
            msg = f'{p}: cannot read the bag ({exc})'
            raise InputSignalError(msg) from None
        if fs_hz is not None and abs(fs_hz - rec.fs_hz) > 1e-6 * rec.fs_hz:
            msg = f'{p}: fs_hz={fs_hz} Hz given contradicts the bag frames ({rec.fs_hz} Hz)'
            raise InputSignalError(msg)
        meta = dict(rec.metadata)
        return LoadedSignal(samples=np.asarray(rec.samples, dtype=np.float64),
                            fs_hz=float(rec.fs_hz), source=p, kind='bag',
                            settings=settings_from_metadata(meta, p), metadata=meta)
    if p.is_dir():
        msg = f'{p}: a directory but not a rosbag2 bag (no metadata.yaml or .mcap inside)'
        raise InputSignalError(msg)
    from gear_msgs_py.recording import SUPPORTED_SUFFIXES, RecordingError, load_recording

    suffix = p.suffix.lower()
    if suffix not in SUPPORTED_SUFFIXES:
        msg = (f'{p}: unsupported input type {suffix or "(none)"!r}; expected a rosbag2 bag, '
               f'.mcap, or one of {", ".join(SUPPORTED_SUFFIXES)}')
        raise InputSignalError(msg)
    if suffix != '.wav' and fs_hz is None:
        msg = f'{p}: a {suffix} file carries no sample rate; fs_hz is required'
        raise MissingSampleRateError(msg)
    try:
        rec = load_recording(p, fs_hz=fs_hz, column=column)
    except RecordingError as exc:
        raise InputSignalError(str(exc)) from None
    kind = {'.txt': 'csv'}.get(suffix, suffix.lstrip('.'))
    return LoadedSignal(samples=rec.samples, fs_hz=rec.fs_hz, source=p, kind=kind)
