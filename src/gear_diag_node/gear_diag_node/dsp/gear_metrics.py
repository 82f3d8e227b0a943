"""Parts of a time-synchronous average and the standard gear condition metrics on them.

A time-synchronous average (TSA) over one revolution of a shaft with ``z`` teeth, sampled at
``P`` equally spaced angles, is split in the order domain (order = harmonic of the shaft
rate; the mesh harmonics are the orders ``k z``), after Stewart (1977) and the review of
Lebold, McClintic, Campbell, Byington & Maynard (2000) and Samuel & Pines (2005):

* **regular part**: the shaft orders ``1 .. shaft_orders``, the mesh orders ``k z`` and their
  first-order sidebands ``k z +- 1`` (what a healthy gear pair produces);
* **residual signal** ``r``: the TSA minus its mean, the shaft orders and the mesh orders
  (the sidebands are kept: a local fault modulates the mesh);
* **difference signal** ``d``: the TSA minus its mean and the regular part.

Metrics (``N`` points, ``x-bar`` the mean; every moment is about the mean):

========  ===================================================================  ================
FM0       peak-to-peak of the TSA / sum of the mesh-harmonic amplitudes          Stewart 1977
FM4       ``N sum (d - d-bar)^4 / (sum (d - d-bar)^2)^2`` (kurtosis of d)         Stewart 1977
M6A       ``N^2 sum (d - d-bar)^6 / (sum (d - d-bar)^2)^3``                        Martin 1989
M8A       ``N^3 sum (d - d-bar)^8 / (sum (d - d-bar)^2)^4``                        Martin 1989
NA4       ``N sum (r - r-bar)^4 / ((1/M) sum_j sum_i (r_ij - r-bar_j)^2)^2``       Zakrajsek,
          over the run ensemble of ``M`` records ``j`` (the current one last)     Townsend &
                                                                                  Decker 1993
ER        RMS(d) / RMS(regular part)                                              Swansson 1980
========  ===================================================================  ================

For Gaussian noise FM4 and NA4 are 3, M6A 15, M8A 105 (the Gaussian moments). NA4 differs
from the kurtosis of ``r`` by its denominator: the variance averaged over every record since
the start of the run, so a residual that grows over the run (a spreading fault) raises NA4
instead of normalising itself away (Zakrajsek et al. 1993; Dempsey & Zakrajsek 2001).

References
----------
Stewart, R. M. (1977), Some useful data analysis techniques for gearbox diagnostics, ISVR
report MHM/R/10/77. Martin, H. R. (1989), Statistical moment analysis as a means of surface
damage detection, Proc. 7th Int. Modal Analysis Conf. Zakrajsek, J. J., Townsend, D. P. &
Decker, H. J. (1993), An analysis of gear fault detection methods as applied to pitting
fatigue failure data, NASA TM-105950. Swansson, N. S. (1980), Application of vibration
signal analysis techniques to signal monitoring, Conf. on Friction and Wear in Engineering.
Lebold, M. et al. (2000), Review of vibration analysis methods for gearbox diagnostics and
prognostics, Proc. 54th MFPT. Samuel, P. D. & Pines, D. J. (2005), A review of vibration-based
techniques for helicopter transmission diagnostics, J. Sound Vib. 282: 475-508.
"""

from __future__ import annotations

import operator
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gear_diag_node.dsp.errors import DiagnosisError

__all__ = ['AverageParts', 'GearMetrics', 'average_parts', 'energy_ratio', 'fm0', 'fm4',
           'gear_metrics', 'm6a', 'm8a', 'na4', 'residual_sum_of_squares']


@dataclass(frozen=True, eq=False)
class AverageParts:
    """A TSA split in the order domain (see the module docstring).

    Attributes
    ----------
    tsa : numpy.ndarray
        The average over one revolution, signal unit.
    regular : numpy.ndarray
        Shaft orders, mesh orders and their first-order sidebands.
    residual : numpy.ndarray
        TSA minus mean, shaft orders and mesh orders.
    difference : numpy.ndarray
        TSA minus mean and the regular part.
    mesh_amplitudes : numpy.ndarray
        Amplitude of each mesh harmonic ``k z``, ``k = 1 ..``, signal unit.
    teeth : int
        Tooth count of the wheel on this shaft.
    """

    tsa: np.ndarray
    regular: np.ndarray
    residual: np.ndarray
    difference: np.ndarray
    mesh_amplitudes: np.ndarray
    teeth: int


def average_parts(tsa: np.ndarray, teeth: int, *, shaft_orders: int = 2) -> AverageParts:
    """Split a TSA into its regular part, residual and difference signals.

    Parameters
    ----------
    tsa : numpy.ndarray
        ``(P,)`` synchronous average over one revolution, ``P >= 4 teeth``.
    teeth : int
        Tooth count ``z`` of the wheel on the averaged shaft (mesh orders ``k z``).
    shaft_orders : int
        Shaft orders ``1 .. shaft_orders`` counted as regular (once- and twice-per-revolution
        run-out and misalignment).

    Returns
    -------
    AverageParts

    Raises
    ------
    DiagnosisError
        If the TSA is not finite, too short for the tooth count, or the orders are out of
        range.
    """
    y = np.asarray(tsa, dtype=np.float64)
    z = operator.index(teeth)
    n_shaft = operator.index(shaft_orders)
    if y.ndim != 1 or z < 3 or y.shape[0] < 4 * z:
        msg = (f'tsa must be 1-D with at least 4 points per tooth (teeth={teeth!r}), got '
               f'shape {y.shape}')
        raise DiagnosisError(msg)
    if not np.all(np.isfinite(y)):
        msg = 'tsa must be finite'
        raise DiagnosisError(msg)
    if not 0 <= n_shaft < z - 1:
        msg = f'shaft_orders={shaft_orders!r} must be in [0, teeth - 1) = [0, {z - 1})'
        raise DiagnosisError(msg)
    p = y.shape[0]
    spec = np.fft.rfft(y)
    orders = np.arange(spec.shape[0])
    mesh = (orders > 0) & (orders % z == 0)
    shaft = (orders >= 1) & (orders <= n_shaft)
    side = (orders > 0) & ((orders % z == 1) | (orders % z == z - 1)) & (orders > z - 2)
    regular_mask = mesh | shaft | side
    residual_spec = np.where(mesh | shaft | (orders == 0), 0.0, spec)
    regular_spec = np.where(regular_mask, spec, 0.0)
    difference_spec = np.where(regular_mask | (orders == 0), 0.0, spec)
    scale = np.full(spec.shape[0], 2.0 / p)
    scale[0] = 1.0 / p
    if p % 2 == 0:
        scale[-1] = 1.0 / p
    return AverageParts(
        tsa=y,
        regular=np.fft.irfft(regular_spec, p),
        residual=np.fft.irfft(residual_spec, p),
        difference=np.fft.irfft(difference_spec, p),
        mesh_amplitudes=np.abs(spec[mesh]) * scale[mesh],
        teeth=z,
    )


def _moment_ratio(x: np.ndarray, order: int) -> float:
    c = np.asarray(x, dtype=np.float64)
    c = c - c.mean()
    c2 = c * c
    m2 = float(np.mean(c2))
    if m2 <= 0:
        return float('nan')
    powers = {4: lambda: c2 * c2, 6: lambda: c2 * c2 * c2, 8: lambda: (c2 * c2) ** 2}
    return float(np.mean(powers[order]()) / m2 ** (order // 2))


def fm0(parts: AverageParts) -> float:
    """FM0 (Stewart 1977): peak-to-peak of the TSA over the summed mesh-harmonic amplitudes."""
    total = float(np.sum(parts.mesh_amplitudes))
    return float(np.ptp(parts.tsa) / total) if total > 0 else float('nan')


def fm4(parts: AverageParts) -> float:
    """FM4 (Stewart 1977): kurtosis of the difference signal (3 for Gaussian noise)."""
    return _moment_ratio(parts.difference, 4)


def m6a(parts: AverageParts) -> float:
    """M6A (Martin 1989): sixth moment of d over its variance cubed (15 for Gaussian noise)."""
    return _moment_ratio(parts.difference, 6)


def m8a(parts: AverageParts) -> float:
    """M8A (Martin 1989): eighth moment of d over its variance^4 (105 for Gaussian noise)."""
    return _moment_ratio(parts.difference, 8)


def energy_ratio(parts: AverageParts) -> float:
    """Energy ratio (Swansson 1980): RMS of the difference signal over RMS of the regular part."""
    reg = float(np.sqrt(np.mean(parts.regular**2)))
    return float(np.sqrt(np.mean(parts.difference**2)) / reg) if reg > 0 else float('nan')


def residual_sum_of_squares(parts: AverageParts) -> float:
    """``sum_i (r_i - r-bar)^2`` of one record: its term of the NA4 run ensemble."""
    r = parts.residual - parts.residual.mean()
    return float(np.sum(r * r))


def na4(parts: AverageParts, ensemble_sums_of_squares: Sequence[float] = ()) -> float:
    """NA4 (Zakrajsek, Townsend & Decker 1993) of the current record.

    Parameters
    ----------
    parts : AverageParts
        The current record (its residual signal is the numerator's).
    ensemble_sums_of_squares : sequence of float
        :func:`residual_sum_of_squares` of the earlier records of the run, in order; the
        current record is appended to them. Empty: NA4 equals the kurtosis of the residual.

    Returns
    -------
    float
        ``N sum (r - r-bar)^4 / (mean over the M records of sum (r_j - r-bar_j)^2)^2``.
    """
    r = parts.residual - parts.residual.mean()
    sums = [float(s) for s in ensemble_sums_of_squares] + [float(np.sum(r * r))]
    if any(not np.isfinite(s) or s < 0 for s in sums):
        msg = 'ensemble_sums_of_squares must be finite and >= 0'
        raise DiagnosisError(msg)
    mean_ss = float(np.mean(sums))
    if mean_ss <= 0:
        return float('nan')
    r2 = r * r
    return float(r.shape[0] * np.sum(r2 * r2) / mean_ss**2)


@dataclass(frozen=True)
class GearMetrics:
    """FM0, FM4, NA4, M6A, M8A and the energy ratio of one synchronous average."""

    fm0: float
    fm4: float
    na4: float
    m6a: float
    m8a: float
    energy_ratio: float


def gear_metrics(parts: AverageParts,
                 ensemble_sums_of_squares: Sequence[float] = ()) -> GearMetrics:
    """All metrics of the module docstring on one split average."""
    return GearMetrics(fm0=fm0(parts), fm4=fm4(parts),
                       na4=na4(parts, ensemble_sums_of_squares), m6a=m6a(parts),
                       m8a=m8a(parts), energy_ratio=energy_ratio(parts))
