"""Load a user's recording (CSV, WAV, npy, MAT) as one channel of samples (no rclpy needed).

One loader serves every tool that reads plain files (the DAQ file bridge, ``gear-sim import``,
``gear-diag analyze``), so they accept the same files with the same errors.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gear_msgs_py.contract import G_MS2, UNIT
from gear_msgs_py.errors import RecordingError
from gear_msgs_py.validation import real_signal

__all__ = ['G_MS2', 'Recording', 'RecordingError', 'SUPPORTED_SUFFIXES', 'load_recording',
           'to_ms2']

SUPPORTED_SUFFIXES = ('.csv', '.txt', '.wav', '.npy', '.mat')
_UNIT_SCALE = {'m/s^2': 1.0, 'm/s2': 1.0, 'g': G_MS2, 'mm/s^2': 1e-3}


@dataclass(frozen=True, eq=False)
class Recording:
    """One channel of a recording, in m/s^2.

    Attributes
    ----------
    samples : numpy.ndarray
        1-D float64 samples in m/s^2.
    fs_hz : float
        Sample rate in Hz.
    source : pathlib.Path
        The file read.
    column : str
        Which column or variable of the file the samples came from.
    """

    samples: np.ndarray
    fs_hz: float
    source: Path
    column: str

    @property
    def duration_s(self) -> float:
        """Duration in seconds."""
        return self.samples.shape[0] / self.fs_hz


def to_ms2(samples: np.ndarray, unit: str) -> np.ndarray:
    """Convert samples in ``unit`` ('m/s^2', 'g' or 'mm/s^2') to m/s^2."""
    try:
        scale = _UNIT_SCALE[unit]
    except KeyError:
        msg = f'unit={unit!r} is not supported, expected one of {sorted(_UNIT_SCALE)}'
        raise RecordingError(msg) from None
    return np.asarray(samples, dtype=np.float64) * scale


def _pick_column(table: np.ndarray, column: str | int | None, names: list[str] | None,
                 path: Path) -> tuple[np.ndarray, str]:
    if table.ndim == 1:
        return table, names[0] if names else '0'
    if column is None:
        if table.shape[1] != 1:
            listed = names if names else list(range(table.shape[1]))
            msg = f'{path}: {table.shape[1]} columns {listed}; choose one with column='
            raise RecordingError(msg)
        return table[:, 0], names[0] if names else '0'
    if isinstance(column, str) and names and column in names:
        idx = names.index(column)
    else:
        try:
            idx = int(column)
        except ValueError:
            msg = f'{path}: column={column!r} not found; columns are {names}'
            raise RecordingError(msg) from None
    if not 0 <= idx < table.shape[1]:
        msg = f'{path}: column={idx} out of range 0..{table.shape[1] - 1}'
        raise RecordingError(msg)
    return table[:, idx], names[idx] if names else str(idx)


def _load_csv(path: Path, column: str | int | None) -> tuple[np.ndarray, str]:
    with path.open() as fh:
        first = fh.readline()
    delimiter = ',' if ',' in first else None
    cells = first.replace(',', ' ').split()
    try:
        [float(c) for c in cells]
        names, skip = None, 0
    except ValueError:
        names, skip = [c.strip().strip('"') for c in first.strip().split(delimiter)], 1
    try:
        table = np.loadtxt(path, delimiter=delimiter, skiprows=skip, ndmin=2)
    except ValueError as exc:
        msg = f'{path}: not a numeric table ({exc})'
        raise RecordingError(msg) from None
    return _pick_column(table, column, names, path)


#: Longest a MAT file may take to parse, s (the parser runs in a child process).
MAT_PARSE_TIMEOUT_S = 120.0


def _loadmat_child(path: str, conn) -> None:
    import faulthandler

    from scipy.io import loadmat

    faulthandler.disable()  # a crash of the parser is reported by the parent, in one line

    try:
        content = {k: v for k, v in loadmat(path).items() if not k.startswith('__')}
        conn.send(('ok', content))
    except Exception as exc:  # noqa: BLE001 - reported to the parent as text
        conn.send(('error', f'{type(exc).__name__}: {" ".join(str(exc).split())[:200]}'))
    finally:
        conn.close()


def _loadmat_isolated(path: Path) -> dict[str, object]:
    """``scipy.io.loadmat`` run in a child process.

    A damaged file can crash scipy's C parser (a segmentation fault, seen in this suite's
    fuzz test): that must end the child, not the caller.
    """
    import multiprocessing

    ctx = multiprocessing.get_context('fork' if 'fork' in multiprocessing.get_all_start_methods()
                                      else 'spawn')
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_loadmat_child, args=(str(path), child), daemon=True)
    proc.start()
    child.close()
    try:
        if not parent.poll(MAT_PARSE_TIMEOUT_S):
            msg = f'{path}: the MAT parser did not finish within {MAT_PARSE_TIMEOUT_S:g} s'
            raise RecordingError(msg)
        status, payload = parent.recv()
    except EOFError:
        proc.join(5.0)
        msg = (f'{path}: not a readable MAT file (the parser died with exit code '
               f'{proc.exitcode})')
        raise RecordingError(msg) from None
    finally:
        parent.close()
        if proc.is_alive():
            proc.kill()
        proc.join(5.0)
    if status != 'ok':
        msg = f'{path}: not a readable MAT file ({payload})'
        raise RecordingError(msg)
    return payload


def _load_mat(path: Path, column: str | int | None) -> tuple[np.ndarray, str]:
    content = _loadmat_isolated(path)
    arrays = {k: np.asarray(v) for k, v in content.items()
              if isinstance(v, np.ndarray) and v.dtype.kind in 'fiu' and v.size > 1}
    if column is None:
        if len(arrays) != 1:
            msg = f'{path}: variables {sorted(arrays)}; choose one with column='
            raise RecordingError(msg)
        column = next(iter(arrays))
    if str(column) not in arrays:
        msg = f'{path}: variable {column!r} not found; numeric variables are {sorted(arrays)}'
        raise RecordingError(msg)
    return np.squeeze(arrays[str(column)]), str(column)


def _parse(path: Path, suffix: str, column: str | int | None, fs_hz: float | None
           ) -> tuple[np.ndarray, str, float | None]:
    """(samples, column name, sample rate or None) of a file of a supported type."""
    if suffix in ('.csv', '.txt'):
        return (*_load_csv(path, column), fs_hz)
    if suffix == '.npy':
        table = np.load(path, allow_pickle=False)
        if table.ndim > 2:
            msg = f'{path}: array of shape {table.shape}, expected (N,) or (N, channels)'
            raise RecordingError(msg)
        return (*_pick_column(table, column, None, path), fs_hz)
    if suffix == '.wav':
        from scipy.io import wavfile

        rate, table = wavfile.read(path)
        if fs_hz is not None and not math.isclose(fs_hz, rate):
            msg = f'{path}: fs_hz={fs_hz} given but the WAV header says {rate} Hz'
            raise RecordingError(msg)
        if table.dtype.kind in 'iu':  # integer PCM: full scale maps to +/-1 of the unit
            table = table.astype(np.float64) / float(np.iinfo(table.dtype).max)
        return (*_pick_column(table, column, None, path), float(rate))
    return (*_load_mat(path, column), fs_hz)


def load_recording(path: str | Path, *, fs_hz: float | None = None,
                   column: str | int | None = None, unit: str = UNIT) -> Recording:
    """Read one channel of a recording and convert it to m/s^2.

    Parameters
    ----------
    path : str or pathlib.Path
        ``.csv``/``.txt`` (header row optional), ``.wav`` (fs from the file), ``.npy``,
        ``.mat`` (MATLAB v5, via scipy).
    fs_hz : float, optional
        Sample rate in Hz; required except for WAV, where it overrides nothing and must
        match the file if given.
    column : str or int, optional
        Column (CSV name or index, npy/WAV channel index) or MAT variable; required when the
        file holds several.
    unit : str
        Unit of the stored values: 'm/s^2' (default), 'g' or 'mm/s^2'.

    Raises
    ------
    RecordingError
        Naming the file and the problem.
    """
    path = Path(path)
    if not path.is_file():
        msg = f'{path}: no such file'
        raise RecordingError(msg)
    suffix = path.suffix.lower()
    if suffix not in SUPPORTED_SUFFIXES:
        msg = f'{path}: unsupported file type {suffix!r}, expected one of {SUPPORTED_SUFFIXES}'
        raise RecordingError(msg)
    try:
        with warnings.catch_warnings():
            # A parser's warning is a damaged file (wavfile: "Reached EOF prematurely" with
            # the samples cut short; loadtxt: no data): refused like any other damage.
            warnings.simplefilter('error')
            samples, name, fs_hz = _parse(path, suffix, column, fs_hz)
    except RecordingError:
        raise
    except Exception as exc:  # noqa: BLE001 - numpy's and scipy's parsers raise any type
        # (SyntaxError from the npy header literal, zlib and struct errors from MAT streams,
        # UnboundLocalError and ZeroDivisionError from wavfile) on a damaged file.
        text = ' '.join(str(exc).split())[:200]
        what = {'.npy': 'numeric .npy array', '.wav': 'WAV file', '.mat': 'MAT file'}.get(
            suffix, 'numeric table')
        msg = f'{path}: not a readable {what} ({type(exc).__name__}: {text})'
        raise RecordingError(msg) from None
    if fs_hz is None:
        msg = f'{path}: the sample rate is not stored in {suffix} files; give fs_hz'
        raise RecordingError(msg)
    if not (math.isfinite(fs_hz) and fs_hz > 0):
        msg = f'fs_hz={fs_hz} must be a positive number of Hz'
        raise RecordingError(msg)
    samples = real_signal(samples, name=f'{path}: column {name!r}', min_length=2,
                          error=RecordingError)
    return Recording(samples=to_ms2(samples, unit), fs_hz=float(fs_hz), source=path, column=name)
