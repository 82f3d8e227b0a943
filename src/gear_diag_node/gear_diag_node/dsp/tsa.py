"""Angle-domain synchronous averaging over many revolutions, and the impulse pair in it.

A spall repeats once per revolution of its shaft; noise does not. Averaging ``n`` revolutions
at the same shaft *angle* (McFadden 1987, "A revised model for the extraction of periodic
waveforms by time domain averaging", MSSP 1) keeps the first and divides the variance of the
second by ``n``. Two averages are kept per shaft, both in angle bins (every sample goes into
the bin of its angle, so nothing is interpolated away and the cost is one pass over the
samples, a compiled loop, :mod:`._tsa_kernels`):

* the **TSA** of the raw signal, on ``z 2^m`` bins per revolution (no more bins than samples
  per revolution), for the regular part, residual and difference signals and the gear
  metrics of :mod:`.gear_metrics`; the signal is low-passed below the bins' Nyquist order
  before it is binned (:func:`raw_lowpass_gain`), or what lies above folds back into it
  differently for every start angle;
* the **envelope average**: the squared Hilbert envelope of the signal, band-passed in each of
  ``n_bands`` equal bands up to ``fs / 2.56`` after its tooth-periodic part is removed,
  averaged on ``16 z`` bins. A spall excites a resonance whose ringing does not repeat to the
  sample from one revolution to the next (the contact jitters, the speed wanders within a
  revolution): the raw TSA cancels a ringing whose phase moves by more than half a period of
  the resonance (0.1 ms at 5 kHz), the squared envelope does not, so detection and the
  impulse pair use the envelope average (Randall, *Vibration-based Condition Monitoring*,
  2011, Sec. 5.5 on envelope analysis of averaged signals; Antoni & Randall 2006 on the
  squared envelope).

Detection, with a false-alarm rate set explicitly (not a tuned threshold): in the envelope
average ``E(theta)`` of one band, the tooth-periodic part ``b(theta)`` (the median over the
``z`` tooth positions, unmoved by one or two spalled teeth) is divided out, and the orders
``1 .. smooth_orders`` of the ratio, fitted around the impulses rather than through them
(Tukey's biweight, :func:`smooth_modulation`), are removed (once-per-revolution amplitude
modulation by run-out or eccentricity is smooth in angle; a spall is an impulse, and two
spalls a few pitches apart hold much of their energy in those orders). Under noise alone every
revolution contributes an independent squared-envelope value to each bin, so the bin mean of
``n`` revolutions over its expectation is the mean of ``n`` independent positive values with
the squared coefficient of variation ``c^2`` measured from the revolution-to-revolution
spread (1 for one complex Gaussian sample, less when a bin holds several): a gamma
distribution of shape ``a = n / c^2`` is its moment-matched (Satterthwaite 1946) model; the
baseline, a median of ``z`` such values, has ``pi / (2 z)`` times a value's variance, i.e. a
shape ``a_b = 2 z a / pi``, so the ratio is ``F(2 a, 2 a_b)``-distributed. A band is
significant when its largest ratio exceeds the F quantile at ``false_alarm / n_tests``, with
``n_tests`` the bands times the shafts times the detectors (Bonferroni) times the effective
number of independent angles per revolution (Rice 1945, see :func:`_envelope_threshold`). So
the threshold falls as revolutions accumulate, and the false-alarm probability per decision
stays ``false_alarm`` however long the integration.

A second detector looks at the raw TSA itself (:func:`detect_coherent_pair`): a fault response
that is locked to the shaft angle adds up coherently there (power ``n^2`` against the
noise's ``n``), far better than the envelope average's ``sqrt(n)`` gain, and a jittering one
averages away. Its null is exact for Gaussian noise: the band-passed TSA is complex Gaussian
with the variance measured from the revolutions' own spectra, and Rice's upcrossing rate
sets the threshold of its squared envelope over the angle. Both detectors, every band and
both shafts share the false-alarm budget (Bonferroni); the one with the larger score over
its threshold reports the impulses (unless it sees one impulse where the other resolves a
pair around it, :func:`_the_resolved_view`). Before enveloping, the regular part of both shafts'
TSAs (shaft orders, mesh orders, first-order sidebands: a healthy gear with run-out) is
subtracted from the signal in the angle domain, so that neither detector sees it.

Over a long average the noise shrinks and what every real wheel has is left: a
tooth-to-tooth variation (pitch and profile errors of a few per cent), deterministic, not
noise, and no spall. Two guards keep it from being detected: the envelope detector's
threshold grows with the spread of its excess between neighbouring teeth where that exceeds
the noise's, and the peaks of a pair count only where their teeth stand out from the other
teeth of their wheel (Rosner's generalized ESD test, :func:`tooth_outlier_scores`). They
keep the envelope detector near its threshold on such a wheel, not always under it: in the
band of the mesh harmonics a tooth whose gain lies far out among the others stands
out as a spall does (1 % variation at 30 dB: 7 of 10 wheels flagged by either detector, 4
of 10 while the smooth orders were removed by least squares, docs/accuracy.md). The
coherent detector has no floor of its own beyond the noise, and that is a known limit: in
its squared envelope a tooth-to-tooth variation of 1-5 % makes two to four teeth stand 3-11
times above the median tooth, as the simulator's spalls do (their ring-down raises four or
five teeth), so the tooth test cannot tell them apart and such healthy wheels are flagged at
high SNR. Floors tried and rejected because they lost the simulator's spalls at 3000 and
4500 rpm: the band's median over the revolution (an order-statistic CFAR), the envelope's
neighbour-tooth clutter floor, and the tooth test on the envelope's modulus instead of its
square. Telling a spall from a wheel's own pattern needs that wheel's healthy reference
(a baseline), which is why an integrated detection raises no level by default.

The impulse pair: the largest significant peak is the first spall; the largest other local
maximum a whole number of pitches away (within a quarter pitch: two teeth are a whole number
of pitches apart, a lobe of one impulse's ring-down need not be) is the second when it is
significant too, its tooth an outlier too, and at least ``min_second_ratio`` of the first. Their
spacing is ``(H + 1)`` pitches, the shorter way round (:func:`.impulses.h_from_spacing`); their
angles times ``z`` are the tooth positions from the angle reference (the once-per-revolution
pulse when the angle comes from a tacho).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import operator
from collections.abc import Callable, Generator
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from scipy import special

from gear_diag_node.dsp import fft
from gear_diag_node.dsp.angle import (
    angle_from_mesh_phase,
    constant_speed_angle,
    mesh_phase_edge_samples,
)
from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.gear_metrics import (
    AverageParts,
    GearMetrics,
    average_parts,
    gear_metrics,
    na4,
    residual_sum_of_squares,
)
from gear_diag_node.dsp.impulses import h_from_spacing
from gear_diag_node.dsp.kernels import KERNELS
from gear_diag_node.dsp.stats import median
from gear_diag_node.dsp.tsa_baseline import (
    ShaftBaseline,
    SynchronousBaseline,
    align_shift,
    rotate,
)

__all__ = ['BIN_EDGE_OFFSET', 'EVALUATION_STEPS', 'RAW_PASS_FRACTION', 'TOOTH_OUTLIER_ALPHA',
           'AngleAverage', 'AngleBinner', 'EnvelopeDetection', 'IntegratedResult',
           'IntegrationConfig', 'ShaftIntegration', 'SynchronousIntegrator',
           'detect_coherent_pair', 'detect_impulse_pair', 'feed_record', 'integrate_record',
           'raw_lowpass_gain', 'raw_points_per_rev', 'record_baseline', 'smooth_modulation',
           'tooth_outlier_scores']

ShaftName = Literal['pinion', 'gear']
AngleSource = Literal['speed', 'mesh_phase']
DetectionMethod = Literal['envelope', 'coherent']

#: Steps of one evaluation in a stream (``SynchronousIntegrator.update(evaluate=None)``): the
#: envelope and the raw-TSA detector of each shaft, one per window.
EVALUATION_STEPS = 4


@dataclass(frozen=True, eq=False)
class AngleAverage:
    """Average over whole revolutions in angle bins.

    Attributes
    ----------
    mean : numpy.ndarray
        ``(P,)`` mean over revolutions of each bin's mean; bin ``i`` covers
        ``[(i - d) / P, (i + 1 - d) / P)`` rev from the angle reference, ``d`` =
        :data:`BIN_EDGE_OFFSET` (a 2^-7 bin guard against edge rounding).
    rev_variance : numpy.ndarray
        ``(P,)`` variance over revolutions of the bin means (ddof 1), so the standard error of
        ``mean`` is ``sqrt(rev_variance / revolutions)``.
    revolutions : int
        Whole revolutions averaged.
    order_variance : numpy.ndarray or None
        ``(P // 2 + 1,)`` variance of each order's complex amplitude in ``rfft(mean)`` (the
        noise left in the average at that order, from the revolution-to-revolution spread of
        the per-revolution spectra); only from a binner made with ``orders=True``.
    """

    mean: np.ndarray
    rev_variance: np.ndarray
    revolutions: int
    order_variance: np.ndarray | None = None


BIN_EDGE_OFFSET = 2.0**-7
"""Bins of :class:`AngleBinner` start this fraction of a bin before their nominal angle.

Far above the float64 rounding of an angle (< 1e-5 bin up to 1e8 revolutions on a few
thousand bins) and far below a bin (it moves the angle reference by 2^-7 / P rev).
"""


class AngleBinner:
    """Accumulate one or several signals sharing one angle into angle bins, by revolution.

    Samples of a revolution that is not complete yet are kept until a later call completes it;
    a revolution with an empty bin (the first one of a run, entered part-way) is dropped.

    Parameters
    ----------
    n_bins : int
        Bins per revolution; must not exceed the samples per revolution.
    channels : int
        Signals binned together (e.g. the envelopes of every band), all at the same angles.
    orders : bool
        Also keep the sum of the per-revolution power spectra, for
        :attr:`AngleAverage.order_variance`.
    """

    def __init__(self, n_bins: int, *, channels: int = 1, orders: bool = False) -> None:
        self.n_bins = operator.index(n_bins)
        self.channels = operator.index(channels)
        self.orders = bool(orders)
        if self.n_bins < 2:
            msg = f'n_bins={n_bins!r} must be >= 2'
            raise DiagnosisError(msg)
        if self.channels < 1:
            msg = f'channels={channels!r} must be >= 1'
            raise DiagnosisError(msg)
        self.reset()

    def reset(self) -> None:
        """Forget everything (a restart)."""
        c, p = self.channels, self.n_bins
        self._sum = np.zeros((c, p))
        self._sumsq = np.zeros((c, p))
        self._revs = 0
        self._power = np.zeros((c, p // 2 + 1))
        self._pending_v = np.empty((c, 0))
        self._pending_a = np.empty(0)

    @property
    def revolutions(self) -> int:
        """Whole revolutions accumulated."""
        return self._revs

    def add(self, values: np.ndarray, angle_rev: np.ndarray) -> np.ndarray:
        """Add samples with their shaft angles; return the completed revolutions' bin means.

        Parameters
        ----------
        values : numpy.ndarray
            ``(n,)`` samples (one channel) or ``(channels, n)``, any unit.
        angle_rev : numpy.ndarray
            ``(n,)`` their shaft angle, rev, non-decreasing and continuing the previous call's.

        Returns
        -------
        numpy.ndarray
            ``(k, n_bins)`` bin means of the ``k`` revolutions completed by this call (of the
            first channel).
        """
        vals = np.asarray(values, dtype=np.float64).reshape(self.channels, -1)
        v = np.concatenate([self._pending_v, vals], axis=1)
        a = np.concatenate([self._pending_a, np.asarray(angle_rev, dtype=np.float64)])
        if v.shape[1] != a.shape[0]:
            msg = f'values and angle_rev differ in length: {v.shape[1]} vs {a.shape[0]}'
            raise DiagnosisError(msg)
        p = self.n_bins
        if a.size == 0:
            return np.empty((0, p))
        # The bin edges sit BIN_EDGE_OFFSET of a bin before the nominal ones, so that an angle
        # exactly on an edge (every sample of a record whose samples per revolution are a
        # simple fraction, e.g. a simulation) goes to the same side of it whatever the last
        # bit of its rounding: without it, the edge samples fall either way in a pattern set by
        # the rounding of ``n * f / fs``, and that pattern puts lines into the average at
        # orders where the signal has none.
        shifted = a + BIN_EDGE_OFFSET / p
        last = math.floor(shifted[-1])
        # The samples before the last, incomplete revolution (shifted is non-decreasing).
        cut = int(np.searchsorted(shifted, last))
        self._pending_v, self._pending_a = v[:, cut:], a[cut:]  # unshifted: shifted once
        if cut == 0:
            return np.empty((0, p))
        a, v = shifted[:cut], np.ascontiguousarray(v[:, :cut])
        r0 = math.floor(a[0])
        n_rev = math.floor(a[-1]) - r0 + 1
        # Sample i goes to revolution floor(a_i), bin trunc((a_i - floor(a_i)) P) (at most
        # P - 1), its values summed there in sample order (one compiled loop).
        count = np.empty((n_rev, p), dtype=np.int64)
        sums = np.empty((self.channels, n_rev, p))
        KERNELS.bin_by_revolution(v, a, r0, sums, count)
        full = np.all(count > 0, axis=1)
        means = sums[:, full] / count[full]
        self._sum += means.sum(axis=1)
        self._sumsq += (means * means).sum(axis=1)
        self._revs += int(means.shape[1])
        if self.orders and means.shape[1]:
            spec = np.fft.rfft(means, axis=2)
            self._power += (spec.real**2 + spec.imag**2).sum(axis=1)
        return means[0]

    def mean(self, channel: int = 0) -> np.ndarray:
        """The bin means of one channel so far (NaN before the first whole revolution)."""
        if self._revs == 0:
            return np.full(self.n_bins, np.nan)
        return self._sum[channel] / self._revs

    def average(self, channel: int = 0) -> AngleAverage:
        """The average of one channel so far (NaN before the first whole revolution)."""
        n = self._revs
        if n == 0:
            nan = np.full(self.n_bins, np.nan)
            return AngleAverage(mean=nan, rev_variance=nan.copy(), revolutions=0)
        mean = self.mean(channel)
        var = (np.maximum(self._sumsq[channel] - n * mean * mean, 0.0) / (n - 1) if n > 1
               else np.full(self.n_bins, np.nan))
        order_var = None
        if self.orders and n > 1:
            spec = np.fft.rfft(mean)
            mean_power = spec.real**2 + spec.imag**2
            # Var of one revolution's amplitude over n, i.e. the variance left in the mean.
            order_var = np.maximum(self._power[channel] / n - mean_power, 0.0) / (n - 1)
        return AngleAverage(mean=mean, rev_variance=var, revolutions=n,
                            order_variance=order_var)

    def stacked(self) -> tuple[np.ndarray, np.ndarray, int]:
        """Means and revolution variances of every channel, ``(channels, n_bins)`` each."""
        n = self._revs
        if n < 2:
            nan = np.full((self.channels, self.n_bins), np.nan)
            return nan, nan.copy(), n
        mean = self._sum / n
        return mean, np.maximum(self._sumsq - n * mean * mean, 0.0) / (n - 1), n


@dataclass(frozen=True, eq=False)
class EnvelopeDetection:
    """Impulses in one envelope average (see the module docstring).

    Attributes
    ----------
    detected : bool
        The largest peak exceeds the threshold.
    kind : {'none', 'single', 'double'}
        No significant impulse, one per revolution, or two.
    h_estimate : int or None
        Healthy teeth between the two spalled teeth, the shorter way round (double only).
    h_raw : float or None
        Unrounded ``spacing / pitch - 1``.
    peak_angles_rev : tuple of float
        Angles of the impulses found from the angle reference, rev (bin centres).
    tooth_positions : tuple of float
        The same in tooth pitches (``angle * z``).
    excess : tuple of float
        ``ratio - 1`` at the first and second peaks.
    threshold : float
        Excess the gamma quantile allows under noise at the first peak.
    score : float
        First peak's excess over its threshold if its tooth is an outlier among the teeth
        (:func:`tooth_outlier_scores` > 1), else the smaller of the two (> 1: detected).
    false_alarm : float
        False-alarm probability per decision the threshold was set for.
    revolutions : int
        Revolutions averaged.
    ratio : numpy.ndarray
        ``E / b`` with the smooth orders removed (1 under noise).
    teeth : int
        Tooth count of the shaft's wheel.
    method : {'envelope', 'coherent'}
        Average of the squared envelopes, or squared envelope of the raw TSA.
    """

    detected: bool
    kind: Literal['none', 'single', 'double']
    h_estimate: int | None
    h_raw: float | None
    peak_angles_rev: tuple[float, ...]
    tooth_positions: tuple[float, ...]
    excess: tuple[float, float]
    threshold: float
    score: float
    false_alarm: float
    revolutions: int
    ratio: np.ndarray
    teeth: int
    method: DetectionMethod = 'envelope'


def _circ_dist(i: np.ndarray | float, j: float, n: int) -> np.ndarray:
    """Distance of ``i`` from ``j`` the shorter way round a circle of ``n`` (bins, teeth)."""
    d = np.abs(np.asarray(i) - j) % n
    return np.minimum(d, n - d)


def detect_impulse_pair(
    average: AngleAverage,
    teeth: int,
    *,
    independent_bins: float,
    tests: int = 1,
    false_alarm: float = 1e-6,
    smooth_orders: int = 3,
    min_second_ratio: float = 0.3,
) -> EnvelopeDetection:
    """One or two impulses per revolution in a squared-envelope average, and H.

    Parameters
    ----------
    average : AngleAverage
        Envelope average on ``z * T`` bins (``T`` bins per tooth pitch), >= 2 revolutions.
    teeth : int
        Tooth count ``z`` of the averaged shaft's wheel.
    independent_bins : float
        Independent values per revolution (``min(bins, bandwidth / shaft rate)``).
    tests : int
        Other averages examined for the same decision (bands x shafts), for the Bonferroni
        correction.
    false_alarm : float
        Probability, under noise alone, that the decision over all ``tests`` reports an
        impulse.
    smooth_orders : int
        Orders of the ratio removed as smooth modulation (0: none; :func:`smooth_modulation`).
    min_second_ratio : float
        Smallest second excess, as a fraction of the first, counted as a second spall.

    Returns
    -------
    EnvelopeDetection

    Raises
    ------
    DiagnosisError
        If the bins are not a multiple of ``teeth`` or the arguments are out of range.
    """
    z = operator.index(teeth)
    mean = np.asarray(average.mean, dtype=np.float64)
    p = mean.shape[0]
    if z < 3 or p % z or p < 4 * z:
        msg = f'the average has {p} bins: expected a multiple of teeth={teeth!r}, >= 4 per tooth'
        raise DiagnosisError(msg)
    if not 0.0 < false_alarm < 1.0:
        msg = f'false_alarm={false_alarm!r} must be in (0, 1)'
        raise DiagnosisError(msg)
    if not 0.0 < min_second_ratio <= 1.0:
        msg = f'min_second_ratio={min_second_ratio!r} must be in (0, 1]'
        raise DiagnosisError(msg)
    if not 0 <= smooth_orders < p // 4:
        msg = f'smooth_orders={smooth_orders!r} must be in [0, {p // 4})'
        raise DiagnosisError(msg)
    n = average.revolutions
    if n < 2 or not np.all(np.isfinite(mean)) or float(mean.min()) <= 0:
        return EnvelopeDetection(detected=False, kind='none', h_estimate=None, h_raw=None,
                                 peak_angles_rev=(), tooth_positions=(), excess=(0.0, 0.0),
                                 threshold=math.inf, score=0.0, false_alarm=false_alarm,
                                 revolutions=n, ratio=np.ones(p), teeth=z)
    excess, thr = _envelope_batch(mean[np.newaxis], np.asarray(average.rev_variance)[np.newaxis],
                                  n, z, np.array([float(independent_bins)]),
                                  false_alarm / max(1, tests), smooth_orders)
    return _pair(excess[0], thr[0], z, min_second_ratio, false_alarm, n, excess[0] + 1.0,
                 'envelope')


def _envelope_batch(mean: np.ndarray, rev_variance: np.ndarray, n: int, z: int,
                    band_orders: np.ndarray, alpha: float, smooth_orders: int,
                    reference: tuple[np.ndarray, np.ndarray, int] | None = None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Excess ``E / b - 1`` and its threshold for ``B`` envelope averages at once, (B, P).

    ``b`` is the tooth-periodic median of ``E`` itself, or with ``reference`` (a healthy
    record's aligned means, revolution variances and revolutions) that record's ``E`` times
    the band's median gain between the two (a change of load or sensor gain).
    """
    b, p = mean.shape
    per_tooth = p // z
    if reference is None:
        base = np.tile(median(mean.reshape(b, z, per_tooth), axis=1), (1, z))
    else:
        ref_mean, ref_var, ref_n = reference
        gain = median(mean / ref_mean, axis=1, keepdims=True)
        base = gain * ref_mean
    ratio = mean / base
    if smooth_orders:
        ratio = ratio - smooth_modulation(ratio, smooth_orders)
    cv2_bins = rev_variance / (mean * mean)
    cv2 = median(cv2_bins.reshape(b, z, per_tooth), axis=1)
    # The mean of squared-envelope samples of Gaussian noise over a bin has c^2 <= 1 (1: one
    # independent sample, the exponential distribution); 1 is therefore the conservative
    # value, and a larger measured one (impulsive, non-Gaussian noise) is kept.
    shape = n / np.maximum(cv2, 1.0)
    if reference is None:
        # The median over z teeth of gamma means: about 2 z / pi times the shape of one.
        base_shape = shape * (2.0 * z / math.pi)
    else:
        ref_cv2 = median((ref_var / (ref_mean * ref_mean)).reshape(b, z, per_tooth), axis=1)
        base_shape = ref_n / np.maximum(ref_cv2, 1.0)
    thr = _envelope_threshold(shape, base_shape, p, band_orders, alpha)
    excess = ratio - 1.0
    # Clutter floor: every real wheel differs from tooth to tooth, a deterministic spread of
    # the excess over the teeth that stays when the noise's shrinks with the revolutions;
    # where it exceeds the noise's (Var X/Y ~ 1/a + 1/a_b for the F ratio) it scales the
    # threshold (_clutter_scale).
    noise_sd = median(np.sqrt(1.0 / shape + 1.0 / base_shape), axis=1)
    thr = thr * _clutter_scale(excess, z, noise_sd)[:, np.newaxis]
    return excess, np.tile(thr, (1, z))


#: Tukey's biweight tuning constant, in robust standard deviations: 95 % efficiency at the
#: Gaussian (Holland & Welsch 1977).
BIWEIGHT_C = 4.685


def smooth_modulation(ratio: np.ndarray, orders: int, *, max_iter: int = 30,
                      tol: float = 1e-2) -> np.ndarray:
    """The once-per-revolution modulation of envelope ratios: orders ``1 .. orders``, robustly.

    Run-out or eccentricity modulates the envelope smoothly over the revolution; a spall adds
    an impulse a few teeth wide. Setting the orders to zero (a least-squares fit) takes the
    impulses' own low orders with them: two spalls a few pitches apart, or one whose
    ring-down spans two teeth, have much of their energy there, and removing it sinks the
    impulses and raises a wave over every other tooth, which hides them from the tooth test.
    So the orders are fitted with Tukey's biweight by iteratively reweighted least squares
    (Beaton & Tukey 1974; Holland & Welsch 1977), with a free mean, the scale 1.4826 times
    the median absolute residual, started from no modulation (the median): bins more than
    ``BIWEIGHT_C`` robust standard deviations off the fit (the impulses) get no weight. A
    least-squares start would already hold the impulses' low orders, and the biweight, a
    redescending estimator, stays near its start. Under noise alone the weights are close to
    1 and the fit is the least-squares one.

    Parameters
    ----------
    ratio : numpy.ndarray
        ``(B, P)`` ratios over the angle (``P`` bins per revolution).
    orders : int
        Highest order of the modulation (>= 1, < P / 2).
    max_iter : int
        Reweighting steps at most.
    tol : float
        Stop when no coefficient moves by more than this times the biweight's cutoff (1 %:
        0.05 robust standard deviations of a bin, below the standard error of a coefficient
        fitted from a few tens of independent values; measured on the simulator's envelope
        averages, within 0.2 of a bin's standard deviation of the converged fit).

    Returns
    -------
    numpy.ndarray
        ``(B, P)`` fitted orders ``1 .. orders`` (without the mean), to subtract.
    """
    y = np.asarray(ratio, dtype=np.float64)
    b, p = y.shape
    m = operator.index(orders)
    if not 1 <= m < p // 2:
        msg = f'orders={orders!r} must be in [1, {p // 2})'
        raise DiagnosisError(msg)
    design = _fourier_design(p, m)  # (q, P)
    coef = np.zeros((b, design.shape[0]))
    coef[:, 0] = median(y, axis=1)
    for _ in range(max_iter):
        resid = y - coef @ design
        # The residuals' median absolute value (about 0: the fit has a free mean).
        scale = BIWEIGHT_C * 1.4826 * median(np.abs(resid), axis=1, keepdims=True)
        if not np.all(scale > 0):
            break
        u2 = np.square(resid / scale)
        weights = np.square(np.maximum(1.0 - u2, 0.0))
        weighted = weights[:, np.newaxis, :] * design  # (B, q, P)
        gram = weighted @ design.T
        rhs = weighted @ y[..., np.newaxis]
        new = np.linalg.solve(gram, rhs)[..., 0]
        moved = np.max(np.abs(new - coef) / scale)
        coef = new
        if moved <= tol:
            break
    return coef[:, 1:] @ design[1:]


@functools.lru_cache(maxsize=16)
def _fourier_design(p: int, orders: int) -> np.ndarray:
    """Rows 1, cos k theta, sin k theta (k = 1 .. orders) at the ``p`` bin centres."""
    phase = 2.0 * math.pi * (np.arange(p) + 0.5) / p
    k = np.arange(1, orders + 1)[:, np.newaxis]
    design = np.vstack([np.ones(p), np.cos(k * phase), np.sin(k * phase)])
    design.setflags(write=False)
    return design


def _clutter_scale(values: np.ndarray, z: int, noise_sd: np.ndarray | float) -> np.ndarray:
    """Per band, how much the tooth-to-tooth clutter exceeds the noise (>= 1), (B,).

    ``values`` (B, z T) over the angle. The clutter's standard deviation is estimated from
    the differences between neighbouring teeth at the same position in the pitch
    (1.4826 MAD / sqrt 2: blind to smooth once-per-revolution modulation and to what removing
    it leaves, and moved little by the few differences a spall takes part in).
    """
    b, p = values.shape
    by_tooth = values.reshape(b, z, p // z)
    steps = by_tooth - np.roll(by_tooth, 1, axis=1)
    clutter = 1.4826 / math.sqrt(2.0) * median(np.abs(steps).reshape(b, -1), axis=1)
    return np.maximum(1.0, clutter / noise_sd)


#: Significance of the tooth-outlier test per average: the probability that a healthy wheel
#: whose tooth values are Gaussian has a tooth called an outlier. A tooth's value is the
#: maximum over its pitch, whose upper tail is longer: on maxima of 8 Gaussian bins per pitch
#: the rate is 0.7 % for 16 teeth, 1.1 % for 24 and 1.9 % for 80
#: (tests/gear_diag_node/test_tsa.py). It is a second condition beside the significance
#: against the noise, not a false-alarm budget.
TOOTH_OUTLIER_ALPHA = 1e-3


def tooth_outlier_scores(excess: np.ndarray, teeth: int, *,
                         alpha: float = TOOTH_OUTLIER_ALPHA) -> np.ndarray:
    """How far each tooth stands out from the other teeth of its wheel (> 1: an outlier).

    Significance against the noise is not enough over a long average: every real wheel
    differs from tooth to tooth (pitch and profile errors of a few per cent), a deterministic
    pattern whose excess grows against the shrinking noise of the average without being a
    fault. A spall makes one or two teeth (and a neighbour where an impulse straddles a pitch
    boundary) stand out from the others. Each tooth's value ``v_t`` is the largest ``excess``
    in its pitch; the outliers among the ``v_t`` are found by Rosner's generalized ESD test
    (Rosner 1983, "Percentage points for a generalized ESD many-outlier procedure",
    Technometrics 25(2)), one-sided (upwards), for up to ``min(max(2, z // 2 - 1), z - 3)``
    outliers (a spall's ring-down can raise several teeth after it), at level ``alpha`` for a
    Gaussian tooth population: step ``i`` removes the largest remaining
    value and compares ``R_i = (v - mean) / std`` of the remaining ``m = z - i + 1`` values with
    ``lambda_i = (m - 1) t / sqrt((m - 2 + t^2) m)``, ``t`` Student's quantile at
    ``1 - alpha / m`` with ``m - 2`` degrees of freedom; the outliers are the values removed
    up to the last step with ``R_i > lambda_i``.

    Parameters
    ----------
    excess : numpy.ndarray
        ``(..., z T)`` excess (or ratio) over the angle, ``T`` bins per pitch.
    teeth : int
        Tooth count ``z`` (>= 3).
    alpha : float
        Level of the test per wheel, in (0, 1).

    Returns
    -------
    numpy.ndarray
        ``(..., z)`` per tooth: ``R / lambda`` at its step for the outliers (> 1), and for
        the others their ``(v - mean) / std`` over the non-outliers divided by the next step's
        ``lambda`` (<= 1 for the value removed next).
    """
    x = np.asarray(excess, dtype=np.float64)
    z = operator.index(teeth)
    v = x.reshape(-1, z, x.shape[-1] // z).max(axis=-1)
    rows = v.shape[0]
    r_max, lam = _esd_critical_values(z, float(alpha))
    # Step i removes the i-th largest value: the remaining values are a tail of the sorted
    # ones, whose means and variances come from suffix sums (all rows at once).
    order = np.argsort(-v, axis=1, kind='stable')
    srt = np.take_along_axis(v, order, axis=1)
    s1 = np.cumsum(srt[:, ::-1], axis=1)[:, ::-1]
    s2 = np.cumsum((srt * srt)[:, ::-1], axis=1)[:, ::-1]

    steps = np.arange(r_max + 1)
    n_left = z - steps
    mean = s1[:, :r_max + 1] / n_left
    sd = np.sqrt(np.maximum(s2[:, :r_max + 1] - n_left * mean * mean, 0.0) / (n_left - 1))
    dev = srt[:, :r_max + 1] - mean
    with np.errstate(divide='ignore', invalid='ignore'):
        r = np.where(sd > 0, dev / np.where(sd > 0, sd, 1.0), np.where(dev > 0, np.inf, 0.0))
    ratio = r / lam
    hit = ratio[:, :r_max] > 1.0
    # k outliers: up to the last step that rejects (Rosner), 0 if none.
    k = np.where(hit.any(axis=1), r_max - np.argmax(hit[:, ::-1], axis=1), 0)
    every = np.arange(rows)
    n_rest = z - k
    rest_mean = s1[every, k] / n_rest
    rest_sd = np.sqrt(np.maximum(s2[every, k] - n_rest * rest_mean**2, 0.0) / (n_rest - 1))
    dev_all = srt - rest_mean[:, np.newaxis]
    scale = (rest_sd * lam[k])[:, np.newaxis]
    with np.errstate(divide='ignore', invalid='ignore'):
        out_sorted = np.where(scale > 0, dev_all / np.where(scale > 0, scale, 1.0),
                              np.where(dev_all > 0, np.inf, 0.0))
    # Rosner: everything removed up to step k is an outlier, even where R_i < lambda_i; its
    # score is the largest ratio from its step to step k.
    masked = np.where(steps[np.newaxis, :r_max] < k[:, np.newaxis], ratio[:, :r_max], -np.inf)
    tail_max = np.maximum.accumulate(masked[:, ::-1], axis=1)[:, ::-1]
    is_out = steps[np.newaxis, :r_max] < k[:, np.newaxis]
    out_sorted[:, :r_max] = np.where(is_out, np.maximum(tail_max, 1.0 + 1e-12),
                                     out_sorted[:, :r_max])
    out = np.empty_like(v)
    np.put_along_axis(out, order, out_sorted, axis=1)
    return out.reshape(*x.shape[:-1], z)


@functools.lru_cache(maxsize=64)
def _esd_critical_values(z: int, alpha: float) -> tuple[int, np.ndarray]:
    """Rosner's ``lambda_i`` for ``i = 1 .. r_max + 1`` (one-sided), and ``r_max``."""
    r_max = min(max(2, z // 2 - 1), z - 3)
    m = z - np.arange(r_max + 1)  # values left at each step
    t = special.stdtrit(m - 2, 1.0 - alpha / m)
    lam = (m - 1) * t / np.sqrt((m - 2 + t * t) * m)
    lam.setflags(write=False)
    return r_max, lam


def _combined_scores(excess: np.ndarray, thr: np.ndarray, z: int
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Per band, the best tooth's score (B,) and the tooth outlier scores (B, z).

    See :func:`_tooth_score` and :func:`tooth_outlier_scores`.
    """
    b, p = excess.shape
    sig = (excess / thr).reshape(b, z, p // z).max(axis=2)
    outlier = tooth_outlier_scores(excess, z)
    return _tooth_score(sig, outlier).max(axis=1), outlier


def _tooth_score(significance: np.ndarray, outlier: np.ndarray) -> np.ndarray:
    """The significance of an outlying tooth; of another, the smaller of the two (<= 1).

    So a score > 1 needs both tests, and among the teeth that pass, bands and shafts are
    ranked by how far they stand above the noise.
    """
    return np.where(outlier > 1.0, significance, np.minimum(significance, outlier))


def _pair(excess: np.ndarray, thr: np.ndarray, z: int, min_second_ratio: float,
          false_alarm: float, n: int, ratio: np.ndarray, method: DetectionMethod,
          outlier: np.ndarray | None = None) -> EnvelopeDetection:
    """First and second peaks of ``excess`` against the per-bin threshold ``thr``.

    A peak counts when it exceeds the threshold *and* its tooth is an outlier among the teeth
    (:func:`tooth_outlier_scores`, computed here unless given); the score is as
    :func:`_tooth_score` ranks it. The second peak needs both as well: where the two impulses
    merge into one ridge (a narrow band, few bins per pitch), the largest maximum left a whole
    number of pitches away is noise or ring-down on an ordinary tooth, and its spacing would
    give a wrong H; the result is then a single impulse.
    """
    p = excess.shape[0]
    per_tooth = p // z
    if outlier is None:
        outlier = tooth_outlier_scores(excess, z)
    left, right = np.roll(excess, 1), np.roll(excess, -1)
    maxima = np.flatnonzero((excess > left) & (excess >= right))
    if maxima.size == 0:
        maxima = np.array([int(np.argmax(excess))])
    i1 = int(maxima[np.argmax(excess[maxima])])
    e1 = float(excess[i1])
    score = float(_tooth_score(np.float64(e1 / float(thr[i1])), outlier[i1 // per_tooth]))
    # Two spalled teeth lie a whole number (>= 1) of pitches apart: a second peak within a
    # quarter pitch of that is a candidate; a lobe of the first one's ring-down is not.
    pitches = _circ_dist(maxima, i1, p) / per_tooth
    whole = np.round(pitches)
    others = maxima[(whole >= 1) & (np.abs(pitches - whole) <= 0.25)]
    i2 = int(others[np.argmax(excess[others])]) if others.size else -1
    e2 = float(excess[i2]) if i2 >= 0 else 0.0

    def angle(i: int) -> float:
        return (i + 0.5) / p

    common = {'excess': (e1, e2), 'threshold': float(thr[i1]), 'score': score,
              'false_alarm': false_alarm, 'revolutions': n, 'ratio': ratio, 'teeth': z,
              'method': method}
    if score <= 1.0:
        return EnvelopeDetection(detected=False, kind='none', h_estimate=None, h_raw=None,
                                 peak_angles_rev=(), tooth_positions=(), **common)
    second = (i2 >= 0 and e2 > float(thr[i2]) and e2 >= min_second_ratio * e1
              and float(outlier[i2 // per_tooth]) > 1.0)
    if not second:
        return EnvelopeDetection(detected=True, kind='single', h_estimate=None, h_raw=None,
                                 peak_angles_rev=(angle(i1),), tooth_positions=(angle(i1) * z,),
                                 **common)
    spacing = float(_circ_dist(i2, i1, p)) / p
    h, raw = h_from_spacing(spacing, 1.0 / z, z)
    first, last = sorted((i1, i2))
    angles = (angle(first), angle(last))
    return EnvelopeDetection(detected=True, kind='double', h_estimate=h, h_raw=raw,
                             peak_angles_rev=angles, tooth_positions=tuple(a * z for a in angles),
                             **common)


def detect_coherent_pair(
    average: AngleAverage,
    teeth: int,
    band_orders: tuple[float, float],
    *,
    tests: int = 1,
    false_alarm: float = 1e-6,
    shaft_orders: int = 2,
    min_second_ratio: float = 0.3,
) -> EnvelopeDetection:
    """Impulses in the squared envelope of a band of the raw TSA's difference signal.

    What repeats to the sample every revolution (a simulated spall, a fault locked to the
    shaft angle) adds up coherently in the raw TSA: its power in the average grows as ``n^2``
    against the noise's ``n``, where the envelope average gains only ``sqrt(n)``. Under
    Gaussian noise, the band-passed average's analytic signal is a circular complex Gaussian
    whose variance is the sum of the order variances in the band
    (:attr:`AngleAverage.order_variance`, measured from the revolutions themselves), so its
    squared modulus over that variance is exponential with mean 1 at every angle; the
    threshold is ``ln(n_tests / false_alarm)`` with ``n_tests`` the independent angles
    (the band's width in orders) times ``tests`` (Bonferroni).

    Over a long average the noise shrinks and what every real wheel has, a tooth-to-tooth
    variation (pitch and profile errors), is left: deterministic, not noise, and no spall.
    The peaks of a pair count only where their teeth stand out from the other teeth
    (:func:`tooth_outlier_scores`), which does not keep a variation of a few per cent from
    being detected at high SNR (see the module notes). The squared modulus is divided by the
    noise mean alone: a spall's ring-down in the raw average spreads over much of the
    revolution, so a floor taken from the band's own median (an order-statistic CFAR) rises
    with the fault it should reveal.

    Parameters
    ----------
    average : AngleAverage
        Raw-signal average with ``order_variance`` (a binner with ``orders=True``).
    teeth : int
        Tooth count of the shaft's wheel.
    band_orders : tuple of float
        Lowest and highest order of the band (frequency / shaft rate).
    tests, false_alarm, min_second_ratio
        As in :func:`detect_impulse_pair`.
    shaft_orders : int
        Shaft orders in the regular part (see :func:`.gear_metrics.average_parts`).

    Returns
    -------
    EnvelopeDetection
        ``ratio`` is the squared envelope over the noise's mean (mean 1 under noise).
    """
    z = operator.index(teeth)
    mean = np.asarray(average.mean, dtype=np.float64)
    p = mean.shape[0]
    n = average.revolutions
    if average.order_variance is None or n < 2 or not np.all(np.isfinite(mean)):
        return EnvelopeDetection(detected=False, kind='none', h_estimate=None, h_raw=None,
                                 peak_angles_rev=(), tooth_positions=(), excess=(0.0, 0.0),
                                 threshold=math.inf, score=0.0, false_alarm=false_alarm,
                                 revolutions=n, ratio=np.zeros(p), teeth=z, method='coherent')
    ratio, thr = _coherent_batch(average, z, [band_orders], false_alarm / max(1, int(tests)),
                                 shaft_orders)
    return _pair(ratio[0], np.full(p, thr[0]), z, min_second_ratio, false_alarm, n, ratio[0],
                 'coherent')


def _regular_orders(p: int, z: int, shaft_orders: int) -> np.ndarray:
    """``(p // 2 + 1,)`` bool: the orders of the regular part, which no detector tests.

    Shaft orders, mesh orders and their first sidebands: what a healthy pair does.
    """
    orders = np.arange(p // 2 + 1)
    rem = orders % z
    return (orders <= shaft_orders) | (rem == 0) | (rem == 1) | (rem == z - 1)


#: Orders where the anti-alias low-pass keeps less than this are not restored in the regular
#: part nor tested by the coherent detector (their division by the gain would raise noise,
#: not restore a line).
RAW_MIN_RESTORED_GAIN = 0.1


def _restorable(lowpass: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The orders the anti-alias low-pass can be divided back out of, and the divisor.

    ``(kept, gain)``: ``kept`` where ``lowpass >= RAW_MIN_RESTORED_GAIN``; ``gain`` the
    low-pass's gain there and 1 elsewhere (those orders are dropped by the caller).
    """
    kept = lowpass >= RAW_MIN_RESTORED_GAIN
    return kept, np.where(kept, lowpass, 1.0)


def _regular_gain(p: int, z: int, shaft_orders: int, *, mesh_orders: bool,
                  lowpass: np.ndarray | None = None) -> np.ndarray:
    """Per order of a ``p``-bin TSA, the gain that turns it into its regular part to subtract.

    1 on :func:`_regular_orders` except order 0 (and, with ``mesh_orders`` False, the mesh
    orders: the gear's mesh orders are the pinion's, removed once on the pinion), 0 elsewhere;
    divided by ``sinc^3(k / P)``, which undoes the bin average (a boxcar of 1/P rev, response
    sinc(k/P)) and pre-empts the linear interpolation between bin centres (sinc^2(k/P)), so
    that the high mesh harmonics cancel; and divided by the anti-alias low-pass's gain at each
    order (``lowpass``, ``(p // 2 + 1,)``, :func:`raw_lowpass_gain`) where it keeps at least
    :data:`RAW_MIN_RESTORED_GAIN`, because the regular part is subtracted from the signal
    before that filter.
    """
    orders = np.arange(p // 2 + 1)
    keep = _regular_orders(p, z, shaft_orders) & (orders > 0)
    if not mesh_orders:
        keep &= orders % z != 0
    gain = 1.0 / np.sinc(orders / p) ** 3
    if lowpass is not None:
        kept, divisor = _restorable(lowpass)
        keep &= kept
        gain = gain / divisor
    return np.where(keep, gain, 0.0)


def _coherent_batch(average: AngleAverage, z: int, band_orders: list[tuple[float, float]],
                    alpha: float, shaft_orders: int, lowpass: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """``|a|^2 / E|a|^2`` (B, P) and its threshold (B,) for ``B`` bands of one raw average.

    ``lowpass`` (``(P // 2 + 1,)``): the anti-alias gain the average was binned through
    (:func:`raw_lowpass_gain`); each order is divided by it where it keeps at least
    :data:`RAW_MIN_RESTORED_GAIN` (and its variance by its square), so that a band reaching
    into the filter's edge keeps its width, hence its time resolution; orders below that are
    not tested.
    """
    mean = np.asarray(average.mean, dtype=np.float64)
    var = np.asarray(average.order_variance, dtype=np.float64)
    p = mean.shape[0]
    # The bands hold no regular order, so a band of the difference signal is that of the
    # average itself (see .gear_metrics.average_parts).
    spec = np.fft.rfft(mean)
    orders = np.arange(spec.shape[0])
    regular = _regular_orders(p, z, shaft_orders)
    lo = np.array([max(o[0], 1.0) for o in band_orders])[:, np.newaxis]
    hi = np.array([min(o[1], p / 2 - 1) for o in band_orders])[:, np.newaxis]
    band = (orders >= lo) & (orders <= hi) & ~regular
    if lowpass is not None:
        kept, divisor = _restorable(lowpass)
        band &= kept
        spec, var = spec / divisor, var / (divisor * divisor)
    full = np.zeros((len(band_orders), p), dtype=np.complex128)
    full[:, : spec.shape[0]] = np.where(band, 2.0 * spec, 0.0)
    analytic = np.fft.ifft(full, axis=1)
    power = analytic.real**2 + analytic.imag**2
    v = np.where(band, var, 0.0)
    total = v.sum(axis=1)
    noise = 4.0 * total / (p * p)
    ok = total > 0
    safe = np.where(ok, total, 1.0)
    centre = (v * orders).sum(axis=1) / safe
    b_rms = np.sqrt((v * (orders - centre[:, np.newaxis]) ** 2).sum(axis=1) / safe)
    ratio = np.where(ok[:, np.newaxis], power / np.where(ok, noise, 1.0)[:, np.newaxis], 0.0)
    thr = np.array([_rice_exponential_threshold(float(w), alpha) if good else math.inf
                    for w, good in zip(b_rms, ok, strict=True)])
    return ratio, thr


def _rice_exponential_threshold(b_rms_orders: float, alpha: float) -> float:
    """Level ``u`` that ``|a|^2 / E|a|^2`` of a complex Gaussian band exceeds w.p. ``alpha``.

    "Anywhere in one revolution": the maximum over the angle, not one bin.

    Rice (1945): the envelope of a Gaussian band with RMS bandwidth ``B`` (orders) crosses
    ``sqrt(u E|a|^2)`` upwards ``2 sqrt(pi u) B exp(-u)`` times per revolution on average, and
    starts above it with probability ``exp(-u)``; their sum bounds the exceedance probability
    (and equals it in the far tail). Solved by fixed-point iteration.
    """
    u = math.log(1.0 / alpha)
    # The map contracts by ~1 / (2u) per step (u > 10 here): six steps reach 1e-8.
    for _ in range(6):
        u = math.log((2.0 * math.sqrt(math.pi * u) * b_rms_orders + 1.0) / alpha)
    return u


def _envelope_threshold(shape: np.ndarray, base_shape: np.ndarray, bins: int,
                        band_orders: np.ndarray, alpha: float) -> np.ndarray:
    """Excess of a gamma-distributed envelope average exceeded anywhere w.p. ``alpha``.

    The ratio fluctuates as a smooth process whose spectrum (that of a squared envelope of a
    band ``W`` orders wide: a triangle up to ``W``) has RMS width ``W / sqrt(6)``; by Rice's
    formula a Gaussian process of that width crosses ``c`` standard deviations upwards
    ``(W / sqrt(6)) exp(-c^2 / 2)`` times per revolution, ``c sqrt(2 pi) / sqrt(6)`` times more
    often than ``W`` independent values exceed it. That many tests (at most the bins) set the
    tail probability of one bin, whose ratio to the baseline is ``F(2 a, 2 a_b)``-distributed
    (a gamma mean of shape ``a`` over the baseline's, of shape ``a_b``). ``shape`` and
    ``base_shape`` are (B, T) (bands x bins per tooth), ``band_orders`` (B,).
    """
    w = np.asarray(band_orders, dtype=np.float64)
    c = np.full(w.shape, 3.0)
    for _ in range(4):
        tests = np.clip(c * math.sqrt(2.0 * math.pi / 6.0) * w, 1.0, float(bins))
        c = -special.ndtri(alpha / tests)
    # A bin over the baseline is a ratio of two independent gamma means: F(2a, 2a_b).
    q = special.fdtri(2.0 * shape, 2.0 * base_shape, 1.0 - (alpha / tests)[:, np.newaxis])
    return q - 1.0


RAW_PASS_FRACTION = 0.9
"""The raw TSA's anti-alias low-pass is flat up to this fraction of the bins' Nyquist order."""


def raw_lowpass_gain(f_hz: np.ndarray, pass_hz: float, stop_hz: float) -> np.ndarray:
    """Gain of the raw TSA's anti-alias low-pass: 1 up to ``pass_hz``, 0 from ``stop_hz``.

    A bin of the raw TSA is the mean of the samples whose angle falls in it: a box-car of
    ``1/P`` rev sampled at ``P`` points per revolution, so every order above the bins'
    Nyquist order ``P/2`` folds back onto ``P - k``. Which samples a bin holds moves with the
    fraction of a bin at which the run's angle reference falls, so the folded part differs
    from run to run and a healthy record no longer cancels against its own baseline (8 bins
    per pitch at 13.4 samples per pitch on the SpectraQuest records: docs/accuracy.md). The
    signal is low-passed before it is binned (the anti-alias filter of any resampling to the
    angle domain: McFadden 1987; Bonnardot et al. 2005), with a raised-cosine edge from
    ``pass_hz`` to ``stop_hz``.

    Parameters
    ----------
    f_hz : numpy.ndarray
        Frequencies, Hz.
    pass_hz, stop_hz : float
        Edges of the transition band, Hz (``0 < pass_hz < stop_hz``).

    Returns
    -------
    numpy.ndarray
        Gain in [0, 1] at ``f_hz``.
    """
    u = np.clip((np.abs(np.asarray(f_hz, dtype=np.float64)) - pass_hz) / (stop_hz - pass_hz),
                0.0, 1.0)
    return 0.5 + 0.5 * np.cos(np.pi * u)


def raw_points_per_rev(fs_hz: float, mesh_hz: float, teeth: int) -> int:
    """Bins per revolution of the raw TSA: ``z 2^m``, at most the samples per revolution."""
    per_tooth = fs_hz / mesh_hz
    if per_tooth < 4:
        msg = f'mesh_hz={mesh_hz:g} leaves {per_tooth:.2f} samples per tooth (need >= 4)'
        raise DiagnosisError(msg)
    return int(teeth) * 2 ** int(math.floor(math.log2(per_tooth)))


@dataclass(frozen=True)
class IntegrationConfig:
    """Settings of :class:`SynchronousIntegrator`.

    Attributes
    ----------
    teeth_pinion, teeth_gear : int
        Tooth counts (the pinion shaft turns at the given speed).
    angle_source : {'speed', 'mesh_phase'}
        Shaft angle from the given speed (constant within a window; a tacho or exact rpm), or
        from the phase of the strongest pinion mesh harmonic (follows a slow drift).
    n_bands : int
        Equal bands from 0 to ``max_frequency_hz`` searched for the impulses.
    max_frequency_hz : float or None
        Top of the highest band; ``None``: ``fs / 2.56`` (the analysis span).
    points_per_tooth : int
        Envelope-average bins per tooth pitch, at most (as a power of two) the samples per
        pitch.
    false_alarm : float
        False-alarm probability per decision (all bands and both shafts together).
    smooth_orders : int
        Orders removed from the envelope ratio as smooth modulation.
    min_second_ratio : float
        Second impulse at least this fraction of the first.
    shaft_orders : int
        Shaft orders counted in the regular part (gear metrics).
    record_revolutions : int
        Revolutions per record of the NA4 run ensemble.
    speed_tolerance : float
        Relative change of the given shaft speed from the run's first that restarts the
        averages.
    guard_s : float
        Samples this close to a window's ends are not used (band-pass end effects); windows
        must overlap by at least twice this.
    evaluate_every_s : float
        :meth:`SynchronousIntegrator.update` re-runs the detection once this much new signal
        has been averaged (s) and returns the previous result in between (0: every call); the
        averages change little within a second.
    """

    teeth_pinion: int = 16
    teeth_gear: int = 24
    angle_source: AngleSource = 'speed'
    n_bands: int = 8
    max_frequency_hz: float | None = None
    points_per_tooth: int = 16
    false_alarm: float = 1e-6
    smooth_orders: int = 3
    min_second_ratio: float = 0.3
    shaft_orders: int = 2
    record_revolutions: int = 16
    speed_tolerance: float = 0.01
    guard_s: float = 0.02
    evaluate_every_s: float = 0.0

    def __post_init__(self) -> None:
        def bad(name: str, expected: str) -> DiagnosisError:
            return DiagnosisError(f'{name}={getattr(self, name)!r} must be {expected}')

        for name in ('teeth_pinion', 'teeth_gear'):
            v = getattr(self, name)
            if isinstance(v, bool) or int(v) != v or not 3 <= v <= 1000:
                raise bad(name, 'an integer tooth count in 3..1000')
        if self.angle_source not in ('speed', 'mesh_phase'):
            raise bad('angle_source', "'speed' or 'mesh_phase'")
        if int(self.n_bands) != self.n_bands or not 1 <= self.n_bands <= 64:
            raise bad('n_bands', 'an integer in 1..64')
        if self.max_frequency_hz is not None and not self.max_frequency_hz > 0:
            raise bad('max_frequency_hz', 'None or a positive frequency in Hz')
        if int(self.points_per_tooth) != self.points_per_tooth or not (
                4 <= self.points_per_tooth <= 256):
            raise bad('points_per_tooth', 'an integer in 4..256')
        if not 0.0 < self.false_alarm < 0.5:
            raise bad('false_alarm', 'a probability in (0, 0.5)')
        if int(self.smooth_orders) != self.smooth_orders or self.smooth_orders < 0:
            raise bad('smooth_orders', 'an integer >= 0')
        if not 0.0 < self.min_second_ratio <= 1.0:
            raise bad('min_second_ratio', 'in (0, 1]')
        if int(self.record_revolutions) != self.record_revolutions or (
                self.record_revolutions < 2):
            raise bad('record_revolutions', 'an integer >= 2')
        if not 0.0 < self.speed_tolerance < 0.5:
            raise bad('speed_tolerance', 'in (0, 0.5)')
        if not 0.0 <= self.guard_s < 1.0:
            raise bad('guard_s', 'in [0, 1) s')
        if not 0.0 <= self.evaluate_every_s <= 3600.0:
            raise bad('evaluate_every_s', 'in [0, 3600] s')


@dataclass(frozen=True, eq=False)
class ShaftIntegration:
    """The integrated averages of one shaft.

    Attributes
    ----------
    shaft : {'pinion', 'gear'}
        Which shaft.
    teeth : int
        Tooth count of its wheel.
    tsa : numpy.ndarray
        Raw-signal synchronous average over one revolution (m/s^2).
    metrics : GearMetrics or None
        Gear metrics of ``tsa`` (NA4 over the run's records); None before one revolution.
    detection : EnvelopeDetection
        The best band's impulse analysis (of both detectors, the higher score).
    band_hz : tuple of float
        That band's edges, Hz.
    revolutions : int
        Revolutions in the envelope average.
    envelope, coherent : EnvelopeDetection
        The best band of each detector alone.
    baseline_shift_rev : float or None
        With a baseline, the rotation that aligned it to this average, rev (else None).
    """

    shaft: ShaftName
    teeth: int
    tsa: np.ndarray
    metrics: GearMetrics | None
    detection: EnvelopeDetection
    band_hz: tuple[float, float]
    revolutions: int
    envelope: EnvelopeDetection
    coherent: EnvelopeDetection
    baseline_shift_rev: float | None = None


@dataclass(frozen=True, eq=False)
class IntegratedResult:
    """Result of the synchronous averages since the last restart.

    Attributes
    ----------
    fault_detected : bool
        An impulse is significant on either shaft.
    faulty_shaft : {'pinion', 'gear'} or None
        The shaft whose average shows it most clearly.
    kind : {'none', 'single', 'double'}
        Its impulse count per revolution.
    h_estimate : int or None
        H on that shaft (double only).
    tooth_positions : tuple of float
        Positions of its impulses in tooth pitches from the angle reference.
    revolutions : int
        Pinion revolutions averaged.
    integration_s : float
        Signal time averaged, s.
    pinion, gear : ShaftIntegration
        Both shafts in full.
    """

    fault_detected: bool
    faulty_shaft: ShaftName | None
    kind: Literal['none', 'single', 'double']
    h_estimate: int | None
    tooth_positions: tuple[float, ...]
    revolutions: int
    integration_s: float
    pinion: ShaftIntegration
    gear: ShaftIntegration

    @property
    def best(self) -> ShaftIntegration:
        """The faulty shaft's integration, else the pinion's."""
        return self.gear if self.faulty_shaft == 'gear' else self.pinion

    def to_dict(self) -> dict[str, object]:
        """Flat JSON-ready values (NaN for what is missing)."""
        m = self.best.metrics
        nan = float('nan')
        return {
            'fault_detected': self.fault_detected,
            'faulty_shaft': self.faulty_shaft,
            'kind': self.kind,
            'h_estimate': self.h_estimate,
            'tooth_positions': [round(t, 3) for t in self.tooth_positions],
            'revolutions': self.revolutions,
            'integration_s': self.integration_s,
            'score': self.best.detection.score,
            'method': self.best.detection.method,
            'band_hz': list(self.best.band_hz),
            'fm0': m.fm0 if m else nan, 'fm4': m.fm4 if m else nan,
            'na4': m.na4 if m else nan, 'm6a': m.m6a if m else nan,
            'm8a': m.m8a if m else nan, 'energy_ratio': m.energy_ratio if m else nan,
            'baseline_shift_rev': (nan if self.best.baseline_shift_rev is None
                                   else self.best.baseline_shift_rev),
        }


@dataclass
class _Shaft:
    name: ShaftName
    teeth: int
    ratio: float  # shaft revolutions per pinion revolution
    raw: AngleBinner
    envelopes: AngleBinner
    regular_gain: np.ndarray  # per raw-TSA order, see _regular_gain
    raw_lowpass: np.ndarray  # per raw-TSA order, the anti-alias gain (raw_lowpass_gain)
    record: list[np.ndarray] = field(default_factory=list)
    record_sums: list[float] = field(default_factory=list)
    last_record: AverageParts | None = None


class SynchronousIntegrator:
    """Running synchronous averages of both shafts across overlapping windows.

    Feed every analysis window with :meth:`update`; samples already averaged (the overlap of
    consecutive windows) are not averaged twice. The averages restart on :meth:`restart`, on a
    new stream run, a window earlier than the last, a skipped stretch of the run with the
    mesh-phase angle (its phase is lost; with the speed angle the count goes on), and when the
    given speed moves more than ``speed_tolerance`` from the run's first.

    With a ``baseline`` (the averages of the same machine when healthy, :meth:`baseline`,
    :mod:`.tsa_baseline`) both detectors test what differs from it, aligned by the rotation
    that matches the raw TSAs best: the envelope averages over the baseline's, the raw TSA minus
    the baseline's. A baseline of other bins, bands, teeth or speed raises
    :class:`DiagnosisError` in :meth:`update`.

    Parameters
    ----------
    fs_hz : float
        Sample rate, Hz.
    config : IntegrationConfig
        Settings.
    baseline : SynchronousBaseline, optional
        Healthy reference.
    """

    def __init__(self, fs_hz: float, config: IntegrationConfig | None = None, *,
                 baseline: SynchronousBaseline | None = None) -> None:
        if not (math.isfinite(fs_hz) and fs_hz > 0):
            msg = f'fs_hz={fs_hz!r} must be a positive number of Hz'
            raise DiagnosisError(msg)
        self.fs_hz = float(fs_hz)
        self.config = config or IntegrationConfig()
        self.reference = baseline
        self.restarts = 0
        self._shafts: list[_Shaft] = []
        self.restart()
        self.restarts = 0

    def restart(self) -> None:
        """Forget the averages (the next window starts a new integration)."""
        self._shaft_hz: float | None = None
        self._run: object = None
        self._end: int | None = None  # absolute index after the last sample averaged
        self._anchor: tuple[int, float] | None = None  # (sample, pinion angle)
        self._samples = 0
        self._shafts = []
        self._bands: list[tuple[float, float]] = []
        self._last: IntegratedResult | None = None
        self._last_eval = 0  # samples averaged when the last evaluation started
        self._pending: Generator[None, None, IntegratedResult] | None = None
        self._gains: dict[int, list[tuple[int, int, np.ndarray]]] = {}
        self.restarts += 1

    @property
    def revolutions(self) -> int:
        """Pinion revolutions in the envelope averages."""
        return self._shafts[0].envelopes.revolutions if self._shafts else 0

    @property
    def integration_s(self) -> float:
        """Signal time averaged since the restart, s."""
        return self._samples / self.fs_hz

    def baseline(self) -> SynchronousBaseline:
        """The averages so far as a healthy reference (of a record known to be healthy).

        Raises
        ------
        DiagnosisError
            Fewer than two revolutions of either shaft have been averaged.
        """
        shafts = []
        for shaft in self._shafts:
            raw = shaft.raw.average()
            env_mean, env_var, n_env = shaft.envelopes.stacked()
            if raw.revolutions < 2 or n_env < 2 or raw.order_variance is None:
                break
            shafts.append(ShaftBaseline(raw.mean.copy(), raw.order_variance.copy(),
                                        raw.revolutions, env_mean.copy(), env_var.copy(), n_env))
        if len(shafts) != 2:
            msg = (f'a baseline needs >= 2 revolutions of both shafts; '
                   f'{self.integration_s:.2f} s averaged')
            raise DiagnosisError(msg)
        cfg = self.config
        return SynchronousBaseline(
            fs_hz=self.fs_hz, shaft_hz=float(self._shaft_hz or 0.0),
            teeth_pinion=int(cfg.teeth_pinion), teeth_gear=int(cfg.teeth_gear),
            bands_hz=np.array(self._bands, dtype=np.float64), angle_source=cfg.angle_source,
            integration_s=self.integration_s,
            pinion=shafts[0], gear=shafts[1])

    def _setup(self, shaft_hz: float) -> None:
        cfg = self.config
        zp, zg = int(cfg.teeth_pinion), int(cfg.teeth_gear)
        mesh = zp * shaft_hz
        top = min(self.fs_hz / 2.56 if cfg.max_frequency_hz is None else cfg.max_frequency_hz,
                  self.fs_hz / 2)
        width = top / cfg.n_bands
        self._bands = [(i * width, (i + 1) * width) for i in range(cfg.n_bands)]
        # The raw TSA's anti-alias low-pass (raw_lowpass_gain): both shafts' raw bins are
        # z 2^m per revolution with the same m, so their Nyquist orders are one frequency,
        # 2^(m-1) f_mesh. It stops a speed tolerance below it, so that the drift the
        # averages allow folds nothing either.
        nyquist_hz = 0.5 * raw_points_per_rev(self.fs_hz, mesh, zp) * shaft_hz
        self._raw_band_hz = (RAW_PASS_FRACTION * nyquist_hz,
                             nyquist_hz * (1.0 - cfg.speed_tolerance))
        self._raw_gains: dict[int, np.ndarray] = {}
        shafts = []
        for name, z, ratio in (('pinion', zp, 1.0), ('gear', zg, zp / zg)):
            # No more bins than samples per revolution (rounded down to z 2^m, as the raw
            # TSA's), or a revolution never fills every bin and none is averaged (a 12.8 kHz
            # record of an 80-tooth wheel at 12 Hz has 13 samples per pitch).
            raw_bins = raw_points_per_rev(self.fs_hz, mesh, z)
            bins = z * min(int(cfg.points_per_tooth), raw_bins // z)
            lowpass = raw_lowpass_gain(np.arange(raw_bins // 2 + 1) * (shaft_hz * ratio),
                                       *self._raw_band_hz)
            shafts.append(_Shaft(
                name=name, teeth=z, ratio=ratio,
                raw=AngleBinner(raw_bins, orders=True),
                envelopes=AngleBinner(bins, channels=len(self._bands)),
                regular_gain=_regular_gain(raw_bins, z, int(cfg.shaft_orders),
                                           mesh_orders=name == 'pinion', lowpass=lowpass),
                raw_lowpass=lowpass))
        if self.reference is not None:
            self.reference.check_matches(
                self.fs_hz, shaft_hz, (zp, zg), self._bands,
                tuple(sh.raw.n_bins for sh in shafts), tuple(sh.envelopes.n_bins for sh in shafts),
                cfg.angle_source)
        self._shafts = shafts
        self._shaft_hz = shaft_hz

    def update(self, window: np.ndarray, shaft_hz: float, *, start_sample: int = 0,
               run: object = 0, angle_rev: np.ndarray | None = None,
               evaluate: bool | None = True) -> IntegratedResult | None:
        """Average the new samples of one window and return the integrated result.

        Parameters
        ----------
        window : numpy.ndarray
            Contiguous samples, m/s^2.
        shaft_hz : float
            Pinion rotation frequency, Hz (given, from a tacho, or estimated).
        start_sample : int
            Index of the window's first sample from the start of the stream run.
        run : hashable
            Stream run (a different value restarts the averages).
        angle_rev : numpy.ndarray, optional
            Pinion angle of every sample of the window, rev, from the run's reference (e.g. a
            once-per-revolution tacho through :func:`.angle.angle_from_pulses`); overrides
            ``angle_source``.
        evaluate : bool or None
            True: run the detection and return the result; False: only average (returns
            None); None (a stream): start the detection when ``config.evaluate_every_s`` of
            new signal has been averaged since the last one started, and carry it out one
            step per call (:data:`EVALUATION_STEPS` calls, on the averages of its first
            call); until it is done, return the previous result. The first result of a run
            comes at once, and with ``evaluate_every_s`` 0 every call's does.

        Returns
        -------
        IntegratedResult or None

        Raises
        ------
        DiagnosisError
            If the window is not 1-D and finite or the speed is out of range.
        """
        x = np.asarray(window, dtype=np.float64)
        fs = self.fs_hz
        cfg = self.config
        if x.ndim != 1 or x.shape[0] < 64 or not np.all(np.isfinite(x)):
            msg = f'window must be 1-D, finite, >= 64 samples; got shape {x.shape}'
            raise DiagnosisError(msg)
        if not (math.isfinite(shaft_hz) and shaft_hz > 0):
            msg = f'shaft_hz={shaft_hz!r} must be a positive number of Hz'
            raise DiagnosisError(msg)
        n = x.shape[0]
        start = int(start_sample)
        # Windows the caller skipped (samples of the run that were never seen) break a tracked
        # mesh phase, but not an angle counted from the sample index at the known speed.
        skipped = self._end is not None and start > self._end
        follows = angle_rev is not None or cfg.angle_source == 'speed'
        if (self._shaft_hz is None or run != self._run or self._end is None
                or (skipped and not follows) or start + n < self._end
                or abs(shaft_hz - self._shaft_hz) > cfg.speed_tolerance * self._shaft_hz):
            if self._shaft_hz is not None:
                self.restart()
            self._setup(float(shaft_hz))
            self._run = run
            self._end = None
        guard = int(round(cfg.guard_s * fs))
        if angle_rev is None and cfg.angle_source == 'mesh_phase':
            # The window's own mesh-phase angle is bent near its ends (angle.py).
            guard = max(guard, mesh_phase_edge_samples(fs, shaft_hz))
        guard = min(guard, n // 4)
        lo = guard if self._end is None else max(guard, self._end - start)
        hi = n - guard
        if angle_rev is not None:
            theta = np.asarray(angle_rev, dtype=np.float64)
            if theta.shape != x.shape:
                msg = f'angle_rev has shape {theta.shape}, the window {x.shape}'
                raise DiagnosisError(msg)
        else:
            theta = self._angle(x, float(shaft_hz), start)
        if hi > lo:
            self._accumulate(x, theta, lo, hi, guard)
            self._samples += hi - lo
            self._end = start + hi
            self._anchor = (start + hi - 1, float(theta[hi - 1]))
        elif self._end is None:
            self._end = start + guard
        if evaluate is None:
            return self._evaluate_in_steps()
        if not evaluate:
            return None
        return self._evaluate_now()

    def _evaluate_now(self) -> IntegratedResult:
        """The whole detection now (a running stepped evaluation is dropped)."""
        self._pending = None
        self._last = self.result()
        self._last_eval = self._samples
        return self._last

    def _evaluate_in_steps(self) -> IntegratedResult | None:
        """Start an evaluation when one is due, advance the running one by one step.

        A step is one detector on one shaft (:data:`EVALUATION_STEPS` per evaluation), so the
        detection adds about a quarter of its cost to each window instead of all of it to
        every fourth. The evaluation reads the averages as they were when it started; its
        result replaces the previous one when its last step is done.
        """
        if self._last is None or self.config.evaluate_every_s == 0:
            # The first result of a run at once; and every window when asked to.
            return self._evaluate_now()
        if self._pending is None:
            due = self._samples - self._last_eval >= self.config.evaluate_every_s * self.fs_hz
            if not due:
                return self._last
            self._pending = self._evaluation()
            self._last_eval = self._samples
        try:
            next(self._pending)
        except StopIteration as done:
            self._pending = None
            self._last = done.value
        return self._last

    def _angle(self, x: np.ndarray, shaft_hz: float, start: int) -> np.ndarray:
        n = x.shape[0]
        if self.config.angle_source == 'mesh_phase':
            theta = angle_from_mesh_phase(x, self.fs_hz, shaft_hz, int(self.config.teeth_pinion))
        else:
            theta = constant_speed_angle(n, self.fs_hz, shaft_hz)
        if self._anchor is not None and start <= self._anchor[0] < start + n:
            i, value = self._anchor
            return theta - theta[i - start] + value
        if self._anchor is not None and self._anchor[0] < start:
            # Skipped windows (speed source only): count on at the current speed.
            i, value = self._anchor
            return theta - theta[0] + value + (start - i) * shaft_hz / self.fs_hz
        # A new run: the angle reference is the run's first sample.
        return theta - theta[0] + start * shaft_hz / self.fs_hz

    def _accumulate(self, x: np.ndarray, theta: np.ndarray, lo: int, hi: int,
                    guard: int) -> None:
        fs = self.fs_hz
        pinion = self._shafts[0]
        # Only the new samples and a guard either side are filtered: the guard keeps the
        # circular wrap of the FFT and the filters' ringing away from the samples used.
        a, b = max(0, lo - guard), min(x.shape[0], hi + guard)
        seg, th_seg = x[a:b], theta[a:b]
        lo, hi = lo - a, hi - a
        n = seg.shape[0]
        n_fft = fft.next_fast_len(n, real=True)
        # The raw TSA bins the anti-aliased signal (raw_lowpass_gain).
        lowpass = self._raw_gains.get(n_fft)
        if lowpass is None:
            lowpass = raw_lowpass_gain(np.arange(n_fft // 2 + 1) * (fs / n_fft),
                                       *self._raw_band_hz)
            self._raw_gains[n_fft] = lowpass
        raw_input = fft.irfft(fft.rfft(seg, n_fft) * lowpass, n_fft)[lo:hi]
        for shaft in self._shafts:
            revs = shaft.raw.add(raw_input, th_seg[lo:hi] * shaft.ratio)
            self._records(shaft, revs)
        # The regular part (shaft orders, mesh orders and their first sidebands: what a healthy
        # pair does, run-out included) is removed before the envelope, so the bands carry what
        # differs from tooth to tooth. The gear's mesh orders are the pinion's: only its shaft
        # orders and sidebands are removed on the gear.
        resid = seg - seg.mean()
        for shaft in self._shafts:
            if shaft.raw.revolutions < 1:
                continue
            p = shaft.raw.n_bins
            regular = np.fft.irfft(np.fft.rfft(shaft.raw.mean()) * shaft.regular_gain, p)
            # Bin i holds the mean over [i, i + 1) / P rev: its value sits at the centre.
            pos = th_seg * (shaft.ratio * p) - 0.5
            pos -= p * np.floor(pos / p)
            resid = resid - np.interp(pos, np.arange(p + 1), np.append(regular, regular[0]))
        spec = fft.rfft(resid, n_fft)
        df = fs / n_fft
        shaft_hz = float(self._shaft_hz or 1.0)
        bins_per_rev = pinion.envelopes.n_bins
        grid = np.arange(n)
        # Complex baseband of every band on one coarser grid: at least two samples per envelope
        # bin, and at least the band's own bins.
        spans = self._gains.get(n_fft)
        if spans is None:
            # The segments have one or two lengths in a stream: their band gains are kept.
            spans = []
            for f_lo, f_hi in self._bands:
                edge = 0.1 * (f_hi - f_lo)
                k0 = max(0, int(math.floor((f_lo - edge / 2) / df)))
                k1 = min(spec.shape[0], int(math.ceil((f_hi + edge / 2) / df)) + 1)
                f = np.arange(k0, k1) * df
                u_lo = (np.clip((f - f_lo) / edge + 0.5, 0.0, 1.0) if f_lo > 0
                        else np.ones(k1 - k0))
                u_hi = np.clip((f_hi - f) / edge + 0.5, 0.0, 1.0)
                gain = (0.5 - 0.5 * np.cos(np.pi * u_lo)) * (0.5 - 0.5 * np.cos(np.pi * u_hi))
                spans.append((k0, k1, gain))
            self._gains[n_fft] = spans
        need = max(max(k1 - k0 for k0, k1, _ in spans),
                   int(math.ceil(2.0 * bins_per_rev * shaft_hz * n / fs)))
        m = fft.next_fast_len(min(need, n_fft))
        base = np.zeros((len(spans), m), dtype=np.complex128)
        for k, (k0, k1, gain) in enumerate(spans):
            base[k, : k1 - k0] = spec[k0:k1] * gain
        z = fft.ifft(base, axis=1, overwrite_x=True)
        power = z.real ** 2 + z.imag ** 2
        step = n_fft / m
        first = int(math.ceil(lo / step))
        last = min(int(math.ceil(hi / step)), int(math.floor((n - 1) / step)) + 1)
        if last <= first:
            return
        th = np.interp(np.arange(first, last) * step, grid, th_seg)
        for shaft in self._shafts:
            shaft.envelopes.add(power[:, first:last], th * shaft.ratio)

    def _records(self, shaft: _Shaft, revs: np.ndarray) -> None:
        """Group completed raw revolutions into NA4 records of ``record_revolutions``."""
        need = int(self.config.record_revolutions)
        for row in revs:
            shaft.record.append(row)
            if len(shaft.record) == need:
                tsa = np.mean(shaft.record, axis=0)
                parts = average_parts(tsa, shaft.teeth, shaft_orders=self.config.shaft_orders)
                shaft.record_sums.append(residual_sum_of_squares(parts))
                shaft.last_record = parts
                shaft.record = []

    def _best_envelope(self, z: int, envelopes: tuple[np.ndarray, np.ndarray, int],
                       orders: list[tuple[float, float]], alpha: float,
                       reference: tuple[np.ndarray, np.ndarray, int] | None = None
                       ) -> tuple[EnvelopeDetection, tuple[float, float]]:
        cfg = self.config
        mean, rev_var, n = envelopes
        p = mean.shape[1]
        if (n < 2 or not np.all(np.isfinite(mean)) or float(mean.min()) <= 0
                or (reference is not None and float(reference[0].min()) <= 0)):
            none = EnvelopeDetection(detected=False, kind='none', h_estimate=None, h_raw=None,
                                     peak_angles_rev=(), tooth_positions=(), excess=(0.0, 0.0),
                                     threshold=math.inf, score=0.0, false_alarm=cfg.false_alarm,
                                     revolutions=n, ratio=np.ones(p), teeth=z)
            return none, self._bands[0]
        widths = np.array([hi - lo for lo, hi in orders])
        excess, thr = _envelope_batch(mean, rev_var, n, z, widths, alpha,
                                      int(cfg.smooth_orders), reference)
        scores, outlier = _combined_scores(excess, thr, z)
        k = int(np.argmax(scores))
        det = _pair(excess[k], thr[k], z, cfg.min_second_ratio, cfg.false_alarm, n,
                    excess[k] + 1.0, 'envelope', outlier[k])
        return det, self._bands[k]

    def _best_coherent(self, shaft: _Shaft, raw: AngleAverage,
                       orders: list[tuple[float, float]], alpha: float
                       ) -> tuple[EnvelopeDetection, tuple[float, float]]:
        cfg = self.config
        z = shaft.teeth
        p = raw.mean.shape[0]
        if raw.order_variance is None or raw.revolutions < 2:
            none = EnvelopeDetection(detected=False, kind='none', h_estimate=None, h_raw=None,
                                     peak_angles_rev=(), tooth_positions=(), excess=(0.0, 0.0),
                                     threshold=math.inf, score=0.0, false_alarm=cfg.false_alarm,
                                     revolutions=raw.revolutions, ratio=np.zeros(p), teeth=z,
                                     method='coherent')
            return none, self._bands[0]
        ratio, thr = _coherent_batch(raw, z, orders, alpha, int(cfg.shaft_orders),
                                     shaft.raw_lowpass)
        scores, outlier = _combined_scores(
            ratio, np.broadcast_to(thr[:, np.newaxis], ratio.shape), z)
        k = int(np.argmax(scores))
        det = _pair(ratio[k], np.full(p, thr[k]), z, cfg.min_second_ratio, cfg.false_alarm,
                    raw.revolutions, ratio[k], 'coherent', outlier[k])
        return det, self._bands[k]

    def result(self) -> IntegratedResult:
        """The integrated result so far."""
        evaluation = self._evaluation()
        while True:
            try:
                next(evaluation)
            except StopIteration as done:
                return done.value

    def _evaluation(self) -> Generator[None, None, IntegratedResult]:
        """The detection on the averages as they are now, in :data:`EVALUATION_STEPS` steps.

        The averages are copied before the first step, so windows averaged between the steps
        do not enter this result; it is the generator's return value.
        """
        cfg = self.config
        shaft_hz = float(self._shaft_hz or 1.0)
        tests = 4 * len(self._bands)  # bands x shafts x (envelope, coherent)
        alpha = cfg.false_alarm / tests
        integration_s = self.integration_s
        snapshots = [(shaft, shaft.raw.average(), shaft.envelopes.stacked(), shaft.last_record,
                      list(shaft.record_sums)) for shaft in self._shafts]
        out: list[ShaftIntegration] = []
        for shaft, own, envelopes, last_record, record_sums in snapshots:
            rate = shaft_hz * shaft.ratio
            orders = [(f_lo / rate, f_hi / rate) for f_lo, f_hi in self._bands]
            raw, envelope_ref, shift_rev = own, None, None
            if self.reference is not None and own.revolutions >= 2:
                raw, envelope_ref, shift_rev = _against_baseline(
                    own, self.reference.shaft(shaft.name), shaft.teeth, int(cfg.shaft_orders))
            env = self._best_envelope(shaft.teeth, envelopes, orders, alpha, envelope_ref)
            yield
            coh = self._best_coherent(shaft, raw, orders, alpha)
            best_env, best_coh = env[0], coh[0]
            best, band = _the_resolved_view(*((coh, env) if coh[0].score > env[0].score
                                               else (env, coh)))
            metrics = None
            tsa = own.mean
            if raw.revolutions >= 1:
                parts = average_parts(tsa, shaft.teeth, shaft_orders=cfg.shaft_orders)
                metrics = gear_metrics(parts)
                if last_record is not None:
                    # NA4 belongs to a record of the run ensemble: the latest complete one,
                    # over the records before it (Zakrajsek et al. 1993).
                    metrics = dataclasses.replace(
                        metrics, na4=na4(last_record, record_sums[:-1]))
            out.append(ShaftIntegration(
                shaft=shaft.name, teeth=shaft.teeth, tsa=tsa, metrics=metrics,
                detection=best, band_hz=band, revolutions=best_env.revolutions,
                envelope=best_env, coherent=best_coh, baseline_shift_rev=shift_rev))
            if len(out) < len(snapshots):
                yield
        pinion, gear = out
        chosen = max((pinion, gear), key=lambda s: s.detection.score)
        if pinion.detection.detected and gear.detection.detected:
            chosen = pinion if _source_is_pinion(pinion, gear) else gear
        detected = chosen.detection.detected
        return IntegratedResult(
            fault_detected=detected,
            faulty_shaft=chosen.shaft if detected else None,
            kind=chosen.detection.kind,
            h_estimate=chosen.detection.h_estimate,
            tooth_positions=chosen.detection.tooth_positions,
            revolutions=pinion.revolutions,
            integration_s=integration_s,
            pinion=pinion, gear=gear)


def _against_baseline(raw: AngleAverage, ref: ShaftBaseline, teeth: int, shaft_orders: int
                      ) -> tuple[AngleAverage, tuple[np.ndarray, np.ndarray, int], float]:
    """The raw TSA minus the aligned baseline's, and the aligned envelope reference.

    The rotation is the raw TSAs' best circular match to a fraction of a bin over the orders
    the detectors test (:func:`.tsa_baseline.align_shift`; not the regular part), applied to
    both of the baseline's averages (:func:`.tsa_baseline.rotate`); the baseline's TSA is
    scaled by the least-squares gain between the two (load or sensor gain). The difference's
    per-order noise is the sum of both averages' (independent records).
    """
    p = raw.mean.shape[0]
    shift = align_shift(raw.mean, ref.raw_mean, orders=~_regular_orders(p, teeth, shaft_orders))
    ref_raw = rotate(ref.raw_mean, shift)
    gain = float(np.dot(raw.mean, ref_raw) / max(float(np.dot(ref_raw, ref_raw)), 1e-300))
    order_var = None
    if raw.order_variance is not None:
        order_var = raw.order_variance + gain * gain * ref.raw_order_variance
    diff = AngleAverage(mean=raw.mean - gain * ref_raw, rev_variance=raw.rev_variance,
                        revolutions=raw.revolutions, order_variance=order_var)
    q = ref.envelope_mean.shape[1]
    env_shift = shift * q / p
    # The envelope averages are smooth and positive; the interpolation's ripple is not let
    # below a millionth of each band's mean.
    floor = 1e-6 * ref.envelope_mean.mean(axis=1, keepdims=True)
    envelope_ref = (np.maximum(rotate(ref.envelope_mean, env_shift), floor),
                    np.maximum(rotate(ref.envelope_rev_variance, env_shift), 0.0),
                    ref.envelope_revolutions)
    return diff, envelope_ref, shift / p


def _the_resolved_view(
    stronger: tuple[EnvelopeDetection, tuple[float, float]],
    other: tuple[EnvelopeDetection, tuple[float, float]],
) -> tuple[EnvelopeDetection, tuple[float, float]]:
    """The shaft's detection: the higher score, unless it is the other's pair seen merged.

    Two impulses a few pitches apart merge into one ridge in a band too narrow for their
    spacing (its time resolution is about ``1 / bandwidth``), or one whose resonance rings
    longer than the spacing. When the higher-scoring detector sees a single impulse where
    the other detector, itself past its threshold, resolves a pair with at least one healthy
    tooth between its two (H >= 1; the single lies on the arc between the pair's two teeth,
    half a pitch either side), both see the same event and the pair is the finer description
    of it: the pair is reported. An adjacent pair (H = 0) is not preferred: one impulse's
    ring-down raises the next tooth too, and at high SNR the envelope average then shows a
    pair one pitch apart where there is one spall (the integrated study read 11 single spalls
    at 30 dB as H = 0 when this rule also took adjacent pairs).
    """
    top, low = stronger[0], other[0]
    if not (top.detected and low.detected and top.kind == 'single' and low.kind == 'double'
            and low.h_estimate is not None and low.h_estimate >= 1):
        return stronger
    z = top.teeth
    s, (p1, p2) = top.tooth_positions[0], low.tooth_positions[:2]
    between = _circ_dist(s, p1, z) + _circ_dist(s, p2, z) <= _circ_dist(p1, p2, z) + 1.0
    return other if between else stronger


def _repetition(det: EnvelopeDetection, shift_rev: float) -> float:
    """Correlation of a detection's ratio over the angle with itself shifted by ``shift_rev``.

    0 where the shift is a whole revolution (no evidence either way) or nothing varies.
    """
    r = np.asarray(det.ratio, dtype=np.float64)
    p = r.shape[0]
    k = int(round((shift_rev % 1.0) * p)) % p
    if k == 0:
        return 0.0
    d = r - r.mean()
    norm = float(np.dot(d, d))
    return float(np.dot(d, np.roll(d, -k)) / norm) if norm > 0 else 0.0


def _source_is_pinion(pinion: ShaftIntegration, gear: ShaftIntegration) -> bool:
    """Which shaft's fault both averages show: the other one sees it at its own period.

    A fault of the pinion recurs every pinion revolution, ``z_p / z_g`` of a gear revolution:
    where the two tooth counts share factors it lands on the same gear angles again and again,
    so the gear's average shows it too, repeated at that shift (16/24 teeth: three times per
    gear revolution; 32/80: five). A gear fault seen in the pinion's average repeats at
    ``z_g / z_p`` of a pinion revolution. The shaft whose fault explains the other's pattern
    is the one whose *partner's* average repeats at its period.
    """
    zp, zg = pinion.teeth, gear.teeth
    in_gear = _repetition(gear.detection, zp / zg)
    in_pinion = _repetition(pinion.detection, zg / zp)
    return in_gear >= in_pinion


def integrate_record(
    x: np.ndarray,
    fs_hz: float,
    shaft_hz: float,
    *,
    config: IntegrationConfig | None = None,
    angle_rev: np.ndarray | None = None,
    window_s: float = 1.0,
    progress: Callable[[float], None] | None = None,
    baseline: SynchronousBaseline | None = None,
) -> IntegratedResult:
    """Synchronous averages of a whole record (the offline form of the running average).

    The record is fed through :class:`SynchronousIntegrator` in windows of ``window_s``
    overlapping by twice the guard, so the result equals what the node reaches after
    streaming the same samples. With ``config.angle_source == 'mesh_phase'`` and no
    ``angle_rev``, the angle is tracked over the whole record at once.

    Parameters
    ----------
    x : numpy.ndarray
        The record, m/s^2.
    fs_hz : float
        Sample rate, Hz.
    shaft_hz : float
        Nominal pinion rotation frequency, Hz.
    config : IntegrationConfig, optional
        Settings.
    angle_rev : numpy.ndarray, optional
        Pinion angle of every sample, rev (e.g. from a tacho).
    window_s : float
        Window length, s.
    progress : callable, optional
        Called with the fraction of the record done, in [0, 1].
    baseline : SynchronousBaseline, optional
        Healthy reference of the same machine (:func:`record_baseline`).

    Returns
    -------
    IntegratedResult
    """
    return feed_record(x, fs_hz, shaft_hz, config=config, angle_rev=angle_rev,
                       window_s=window_s, progress=progress, baseline=baseline).result()


def record_baseline(
    x: np.ndarray,
    fs_hz: float,
    shaft_hz: float,
    *,
    config: IntegrationConfig | None = None,
    angle_rev: np.ndarray | None = None,
    window_s: float = 1.0,
    progress: Callable[[float], None] | None = None,
) -> SynchronousBaseline:
    """The averages of a whole record known to be healthy, as a reference for later ones.

    Parameters and averaging as :func:`integrate_record`; the record must hold at least two
    revolutions of each shaft. Save it with :meth:`.tsa_baseline.SynchronousBaseline.save`.
    """
    return feed_record(x, fs_hz, shaft_hz, config=config, angle_rev=angle_rev,
                       window_s=window_s, progress=progress).baseline()


def feed_record(
    x: np.ndarray,
    fs_hz: float,
    shaft_hz: float,
    *,
    config: IntegrationConfig | None = None,
    angle_rev: np.ndarray | None = None,
    window_s: float = 1.0,
    progress: Callable[[float], None] | None = None,
    baseline: SynchronousBaseline | None = None,
) -> SynchronousIntegrator:
    """A :class:`SynchronousIntegrator` fed with the whole record.

    Parameters as :func:`integrate_record`; one pass gives both its
    :meth:`~SynchronousIntegrator.result` and its :meth:`~SynchronousIntegrator.baseline`.
    """
    cfg = config or IntegrationConfig()
    y = np.asarray(x, dtype=np.float64)
    if y.ndim != 1:
        msg = f'x must be 1-D, got shape {y.shape}'
        raise DiagnosisError(msg)
    if angle_rev is None and cfg.angle_source == 'mesh_phase':
        angle_rev = angle_from_mesh_phase(y, fs_hz, shaft_hz, int(cfg.teeth_pinion))
        # The first and last revolutions of that angle are bent (angle.py): left out.
        edge = min(mesh_phase_edge_samples(fs_hz, shaft_hz), y.shape[0] // 4)
        y, angle_rev = y[edge:y.shape[0] - edge], angle_rev[edge:y.shape[0] - edge]
    elif angle_rev is None:
        angle_rev = constant_speed_angle(y.shape[0], fs_hz, shaft_hz)
    theta = np.asarray(angle_rev, dtype=np.float64)
    if theta.shape != y.shape:
        msg = f'angle_rev has shape {theta.shape}, x {y.shape}'
        raise DiagnosisError(msg)
    integ = SynchronousIntegrator(fs_hz, cfg, baseline=baseline)
    n = y.shape[0]
    win = min(n, int(round(window_s * fs_hz)))
    guard = min(int(round(cfg.guard_s * fs_hz)), win // 4)
    hop = max(1, win - 2 * guard)
    start = 0
    while True:
        stop = min(n, start + win)
        begin = max(0, stop - win)
        integ.update(y[begin:stop], shaft_hz, start_sample=begin, angle_rev=theta[begin:stop],
                     evaluate=False)
        if progress is not None:
            progress(stop / n)
        if stop >= n:
            break
        start += hop
    return integ
