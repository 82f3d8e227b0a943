"""IMF selection by correlation with the original signal (Section 5, step 2)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.vmd import VMDResult

__all__ = ['SelectionResult', 'imf_correlations', 'select_imfs', 'select_vmd_imfs']


@dataclass(frozen=True, eq=False)
class SelectionResult:
    """Which IMFs were kept and the reconstructed signal.

    Attributes
    ----------
    correlations : numpy.ndarray
        ``(K,)`` Pearson correlation coefficient of each IMF with the original signal.
    selected : tuple of int
        Indices of the IMFs summed into ``reconstructed``, ascending.
    reconstructed : numpy.ndarray
        Sum of the selected IMFs, in the signal's unit.
    threshold : float
        The correlation threshold used (the paper's 0.6).
    fallback : bool
        True when no IMF exceeded the threshold and the best-correlated one was used alone.
    note : str
        Human-readable account of the choice.

    """

    correlations: np.ndarray
    selected: tuple[int, ...]
    reconstructed: np.ndarray
    threshold: float
    fallback: bool
    note: str


def imf_correlations(signal: np.ndarray, modes: np.ndarray) -> np.ndarray:
    """Pearson correlation coefficient between each row of ``modes`` and ``signal``.

    A mode with no variance (all constant) gets 0.
    """
    x = np.asarray(signal, dtype=np.float64)
    u = np.atleast_2d(np.asarray(modes, dtype=np.float64))
    if u.shape[-1] != x.shape[0]:
        msg = f'modes have {u.shape[-1]} samples, the signal {x.shape[0]}: they must match'
        raise DiagnosisError(msg)
    xc = x - x.mean()
    uc = u - u.mean(axis=1, keepdims=True)
    denom = np.sqrt(np.sum(uc * uc, axis=1) * np.sum(xc * xc))
    with np.errstate(divide='ignore', invalid='ignore'):
        r = (uc @ xc) / denom
    return np.where(denom > 0, r, 0.0)


def select_imfs(
    signal: np.ndarray, modes: np.ndarray, *, threshold: float = 0.6
) -> SelectionResult:
    """Sum the IMFs whose correlation with ``signal`` exceeds ``threshold``.

    The paper (Section 5, step 2) keeps the IMFs with a correlation coefficient greater than
    0.6 (a "strong correlation" by the usual convention) and sums them into the reconstructed
    signal. When no IMF passes, the best-correlated IMF is used alone and the result says so.

    Parameters
    ----------
    signal : numpy.ndarray
        Original signal, ``(N,)``.
    modes : numpy.ndarray
        IMFs, ``(K, N)``.
    threshold : float
        Correlation threshold in (-1, 1).

    Returns
    -------
    SelectionResult

    """
    _check_threshold(threshold)
    u = np.atleast_2d(np.asarray(modes, dtype=np.float64))
    if u.shape[0] == 0:
        msg = 'modes is empty: need at least one IMF'
        raise DiagnosisError(msg)
    return _select(imf_correlations(signal, u), threshold,
                   lambda selected: u[list(selected)].sum(axis=0))


def select_vmd_imfs(result: VMDResult, *, threshold: float = 0.6) -> SelectionResult:
    """:func:`select_imfs` of a native VMD's modes against the signal it decomposed.

    The same rule, computed on the solver's mode spectra (:class:`~gear_diag_node.dsp.vmd.
    ModeSpectra`): the correlations come from inner products of spectra and only the sum of
    the selected modes is transformed back to the time domain (one DCT-III instead of K, and
    no K x N arrays of modes). Equal to ``select_imfs(signal, result.modes)`` to rounding.

    Parameters
    ----------
    result : VMDResult
        A native-backend result (it has :attr:`~gear_diag_node.dsp.vmd.VMDResult.spectra`).
    threshold : float
        Correlation threshold in (-1, 1).

    Returns
    -------
    SelectionResult

    """
    _check_threshold(threshold)
    if result.spectra is None:
        msg = ("select_vmd_imfs needs a native VMD result (backend='native'); for vmdpy's "
               'use select_imfs(signal, result.modes)')
        raise DiagnosisError(msg)
    spectra = result.spectra
    return _select(spectra.correlations(), threshold,
                   lambda selected: spectra.synthesise(selected, summed=True))


def _check_threshold(threshold: float) -> None:
    if not -1.0 < threshold < 1.0:
        msg = f'threshold={threshold} must be in (-1, 1)'
        raise DiagnosisError(msg)


def _select(r: np.ndarray, threshold: float,
            sum_of: Callable[[tuple[int, ...]], np.ndarray]) -> SelectionResult:
    """The paper's rule on correlations ``r``; ``sum_of(selected)`` reconstructs."""
    passed = np.flatnonzero(r > threshold)
    if passed.size:
        selected = tuple(int(i) for i in passed)
        fallback = False
        listed = ', '.join(f'IMF{i + 1} ({r[i]:.2f})' for i in selected)
        note = f'{len(selected)} IMF(s) with correlation > {threshold:g}: {listed}'
    else:
        best = int(np.argmax(r))
        selected, fallback = (best,), True
        note = (f'no IMF has correlation > {threshold:g}; using the best one alone, '
                f'IMF{best + 1} ({r[best]:.2f})')
    return SelectionResult(correlations=r, selected=selected, reconstructed=sum_of(selected),
                           threshold=float(threshold), fallback=fallback, note=note)
