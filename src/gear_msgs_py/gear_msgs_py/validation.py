"""The one check of a signal: 1-D, real, long enough, finite (no rclpy needed).

Every library that takes samples (frames, bags, recordings, VMD, the diagnosis) calls
:func:`real_signal` with its own error class, so the same bad input gets the same words
everywhere.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from gear_msgs_py.errors import FrameError

__all__ = ['real_signal']


def _raise(error: type[Exception], msg: str, kind: str) -> None:
    # FrameError carries the kind of problem (a node counts bad frames by kind).
    if issubclass(error, FrameError):
        raise error(msg, kind=kind)
    raise error(msg)


def real_signal(
    samples: object,
    *,
    name: str = 'signal',
    min_length: int = 1,
    max_length: int | None = None,
    dtype: npt.DTypeLike = np.float64,
    error: type[Exception] = FrameError,
) -> np.ndarray:
    """Return ``samples`` as a C-contiguous 1-D array of ``dtype``, or raise ``error``.

    Parameters
    ----------
    samples : array_like
        The signal, any real numeric dtype (integers included; booleans, complex numbers,
        strings and objects are refused).
    name : str
        What the caller calls it, for the messages (``'samples'``, ``'signal'``...).
    min_length, max_length : int
        Accepted length range, samples (``max_length`` None: no upper limit).
    dtype : numpy dtype
        Of the returned array; the finiteness check applies after the conversion (a float64
        beyond the float32 range is not finite as float32).
    error : exception class
        Raised with the message (e.g. :class:`~gear_msgs_py.errors.FrameError`).

    Raises
    ------
    error
        ``'<name> must be 1-D, got shape (4, 64)'``, ``'<name> must be real, got dtype
        complex128'``, ``'<name> must be real numbers, got dtype <U1'``, ``'<name> has 15
        samples, need at least 16'`` (``'expected 1 to N'`` with a maximum), ``'<name>[20] =
        nan is not finite (1 non-finite samples in total)'``.
    """
    arr = np.asarray(samples)
    if arr.ndim != 1:
        msg = f'{name} must be 1-D, got shape {arr.shape}'
        _raise(error, msg, 'shape')
    if arr.dtype.kind == 'c':
        msg = f'{name} must be real, got dtype {arr.dtype}'
        _raise(error, msg, 'dtype')
    if arr.dtype.kind not in 'fiu':
        msg = f'{name} must be real numbers, got dtype {arr.dtype}'
        _raise(error, msg, 'dtype')
    n = arr.shape[0]
    if max_length is not None and not min_length <= n <= max_length:
        msg = f'{name} has {n} samples, expected {min_length} to {max_length}'
        _raise(error, msg, 'length')
    if n < min_length:
        msg = f'{name} has {n} samples, need at least {min_length}'
        _raise(error, msg, 'length')
    with np.errstate(over='ignore'):  # out of range for dtype: inf, refused just below
        out = np.ascontiguousarray(arr, dtype=dtype)
    finite = np.isfinite(out)
    if not finite.all():
        bad = np.flatnonzero(~finite)
        msg = (f'{name}[{int(bad[0])}] = {out[bad[0]]} is not finite '
               f'({bad.size} non-finite samples in total)')
        _raise(error, msg, 'non_finite')
    return out
