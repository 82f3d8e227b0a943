"""The diagnosis' FFTs: numpy's or scipy's pocketfft behind one interface.

numpy.fft and scipy.fft run the same C++ pocketfft and return the same numbers bit for bit
(``tests/gear_diag_node/test_fft.py``). scipy's complex transforms are faster (about 1.3x
at 65,536 points here: it keeps its plans and can work in place), but importing scipy.fft
costs 0.2-0.3 s, more than a one-shot ``gear-diag analyze`` spends on a window. So the
transforms are numpy's until :func:`use_scipy` is called, which the long-running processes
(``diag_node``, and the benches that time its windows) do once at start-up.

The lengths come from :func:`gear_msgs_py.fft_sizes.next_fast_len` (scipy's rule); the DCTs
of the VMD are always scipy's (numpy has none), imported when a VMD first runs.
"""

from __future__ import annotations

from types import ModuleType

import numpy as np

from gear_msgs_py.fft_sizes import next_fast_len

__all__ = ['backend', 'dct', 'ifft', 'irfft', 'next_fast_len', 'rfft', 'use_scipy']

_backend: ModuleType = np.fft


def use_scipy() -> None:
    """Use scipy.fft from now on in this process (faster complex transforms)."""
    global _backend  # noqa: PLW0603 - one process-wide choice, made at start-up
    import scipy.fft

    _backend = scipy.fft


def backend() -> str:
    """``'numpy'`` or ``'scipy'``: whose transforms run."""
    return 'scipy' if _backend is not np.fft else 'numpy'


def rfft(x: np.ndarray, n: int | None = None, axis: int = -1) -> np.ndarray:
    """Real-input FFT (``numpy.fft.rfft`` semantics)."""
    return _backend.rfft(x, n, axis=axis)


def irfft(x: np.ndarray, n: int | None = None, axis: int = -1) -> np.ndarray:
    """Inverse of :func:`rfft`."""
    return _backend.irfft(x, n, axis=axis)


def ifft(x: np.ndarray, n: int | None = None, axis: int = -1, *,
         overwrite_x: bool = False) -> np.ndarray:
    """Inverse complex FFT; ``overwrite_x`` lets scipy's work in place (numpy ignores it)."""
    if _backend is np.fft:
        return np.fft.ifft(x, n, axis=axis)
    return _backend.ifft(x, n, axis=axis, overwrite_x=overwrite_x)


def dct(x: np.ndarray, type: int = 2, axis: int = -1) -> np.ndarray:  # noqa: A002 - scipy's name
    """``scipy.fft.dct`` on one worker thread."""
    import scipy.fft

    return scipy.fft.dct(x, type=type, axis=axis, workers=1)
