"""Anti-alias filter of the simulated acquisition, applied exactly at the stiffness jumps.

A real acquisition low-pass filters the sensor signal before sampling (the B&K 3560C of the
paper samples at 65,536 Hz for a 25.6 kHz span = fs/2.56). The simulated pinion acceleration
a(t) is smooth between the instants t_i where a tooth pair enters or leaves contact; there
k_m jumps, and a(t), da/dt, d2a/dt2, ... all jump. Sampling a(t) directly folds the slowly
decaying spectrum of these discontinuities (1/f, 1/f^2, 1/f^3 ...) from above fs/2 back
into the band, in a pattern that repeats with the beat of the mesh period and the sample
period (every 4096 samples = 16 Hz at 1500 rpm): lines a diagnosis reads as a fault.

Method (band-limited jump responses, a generalisation of BLEP/BLAMP). Write the sampled
signal as a_0(t) + sum_i u(t - t_i) D_i(t), where D_i = a_+ - a_- is the difference of the
solutions after and before the jump continued through t_i. Over the short filter support
(+- ``half_width`` samples, 0.49 ms) both sides are the frozen linear systems of
:meth:`~.dynamics.LinearGearModel.augmented` (k_m, e, e' and F_0 held at their values at
t_i), so D_i(t) = (c_+ e^{A_+ t} - c_- e^{A_- t}) x_i for the state x_i at the jump. The ideal
linear-phase filter h (Kaiser-windowed sinc, -6 dB at f_c) applied to u D_i, minus u D_i, is
then a fixed table per jump type times x_i:

    y[n] = a(nT) + sum_i  sum_c  x_i,c [F_c(n - t_i/T) - u(n - t_i/T) Y_c(n - t_i/T)],

with Y_c the response of state component c and F_c = h * (u Y_c). All orders of the jump
(step, kink, ...) are filtered at once, which a step/ramp (BLEP/BLAMP) pair does not do
here: the bearing and mesh modes (up to 12 kHz) make d2a/dt2 jump by ~(7e4 1/s)^2 times the
step, whose 1/f^3 alias still leaves a 64 Hz envelope line at 5 % of the unfiltered one.
The smooth remainder a_0 and the continuations carry nothing above f_c worth filtering
(modes <= 12 kHz). ``tests/gear_sim_node/test_model_antialias.py`` compares with a 4x
oversampled run. The filter is zero phase: y[n] belongs to the instant nT (a DAQ's
linear-phase delay compensated in its time stamps), so the simulator computes
``half_width`` samples ahead of what it returns (:class:`BandLimitedStream`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from gear_msgs_py.fft_sizes import next_fast_len
from gear_sim_node.model.kernels import KERNELS
from gear_sim_node.model.matrix_exponential import expm

__all__ = ['DEFAULT_SPAN_RATIO', 'HALF_WIDTH', 'AntiAliasKernel', 'BandLimitedStream',
           'JumpTables', 'anti_alias_kernel', 'jump_tables']

#: Sample rate over analysis span of the usual DAQ setting (65,536 Hz -> 25.6 kHz).
DEFAULT_SPAN_RATIO = 2.56
#: Half support of the filter, samples (0.49 ms at 65,536 Hz).
HALF_WIDTH = 32
#: Stop-band attenuation the Kaiser window is designed for, dB.
STOPBAND_DB = 90.0
#: Table points per sample of the jump responses.
OVERSAMPLE = 128


@dataclass(frozen=True, eq=False)
class AntiAliasKernel:
    """The anti-alias filter h, in units of samples.

    Attributes
    ----------
    cutoff : float
        Cutoff (-6 dB point) over the sample rate, f_c / f_s.
    half_width : int
        h is zero outside [-half_width, half_width] samples.
    beta : float
        Kaiser window parameter (``STOPBAND_DB`` design).
    taps : numpy.ndarray
        h at the integer offsets -half_width .. half_width (unit DC gain): the same filter as a
        discrete FIR (used for the sensor noise).
    """

    cutoff: float
    half_width: int
    beta: float
    taps: np.ndarray

    @property
    def transition(self) -> float:
        """Full transition width (pass edge to stop edge) over f_s, Kaiser's estimate."""
        return (STOPBAND_DB - 7.95) / (2.285 * 2.0 * math.pi * 2 * self.half_width)

    def impulse(self, x: np.ndarray) -> np.ndarray:
        """h(x), x in samples (continuous; integrates to 1 up to the window's truncation)."""
        return _impulse(np.asarray(x, dtype=float), self.cutoff, self.half_width, self.beta)

    def response(self, freq_over_fs: np.ndarray) -> np.ndarray:
        """Amplitude response |H(f)| of the continuous filter at f / f_s."""
        x = np.linspace(-self.half_width, self.half_width, 2 * self.half_width * 64 + 1)
        hx = self.impulse(x)
        f = np.atleast_1d(np.asarray(freq_over_fs, dtype=float))
        return np.abs(np.cos(2.0 * math.pi * np.outer(f, x)) @ hx) / hx.sum()


def _impulse(x: np.ndarray, cutoff: float, half_width: int, beta: float) -> np.ndarray:
    u = np.clip(x / half_width, -1.0, 1.0)
    window = np.i0(beta * np.sqrt(1.0 - u * u)) / np.i0(beta)
    return 2.0 * cutoff * np.sinc(2.0 * cutoff * x) * window * (np.abs(x) <= half_width)


@lru_cache(maxsize=16)
def anti_alias_kernel(cutoff_hz: float, fs_hz: float, half_width: int = HALF_WIDTH
                      ) -> AntiAliasKernel:
    """Design h: Kaiser-windowed sinc, -6 dB at ``cutoff_hz``, ``STOPBAND_DB`` stop band.

    At 65,536 Hz and 25.6 kHz the pass band (gain within 3e-5 of 1) ends at 22.7 kHz and the
    stop band (< -90 dB) starts at 28.5 kHz, below fs/2 = 32.768 kHz.
    """
    cutoff = cutoff_hz / fs_hz
    beta = 0.1102 * (STOPBAND_DB - 8.7)
    taps = _impulse(np.arange(-half_width, half_width + 1, dtype=float), cutoff, half_width,
                    beta)
    taps /= taps.sum()
    taps.setflags(write=False)
    return AntiAliasKernel(cutoff=cutoff, half_width=half_width, beta=beta, taps=taps)


@dataclass(frozen=True, eq=False)
class JumpTables:
    """Band-limiting residual of one kind of jump (frozen systems before and after).

    ``filtered[c]`` is F_c = h * (u Y_c) on x = -W .. W and ``response[c]`` is Y_c on x = 0 .. W
    (x in samples, ``oversample`` points per sample), both for the difference after minus
    before, per unit of augmented state component c.
    """

    filtered: np.ndarray
    response: np.ndarray
    half_width: int
    oversample: int

    @property
    def polyphase(self) -> tuple[np.ndarray, np.ndarray]:
        """The tables by phase, as the jump kernel (:mod:`._antialias_kernels`) reads them.

        F (q + 1, n_comp, 2 W) with [p, c, m] = point m q + p of ``filtered`` and Y
        (q + 1, n_comp, W) with [p, c, m] = point m q + p of ``response``.
        """
        return self._polyphase

    def __post_init__(self) -> None:
        w, q = self.half_width, self.oversample
        phases = np.arange(q + 1)
        f_idx = np.arange(2 * w)[None, :] * q + phases[:, None]
        y_idx = np.arange(w)[None, :] * q + phases[:, None]
        f_pp = np.ascontiguousarray(np.transpose(self.filtered[:, f_idx], (1, 0, 2)))
        y_pp = np.ascontiguousarray(np.transpose(self.response[:, y_idx], (1, 0, 2)))
        f_pp.setflags(write=False)
        y_pp.setflags(write=False)
        object.__setattr__(self, '_polyphase', (f_pp, y_pp))


def _responses(a_x: np.ndarray, c_x: np.ndarray, t_max: int, q: int) -> np.ndarray:
    """c_x e^{a_x t} on t = 0, 1/q, ..., t_max (a_x per sample): (n_comp, t_max q + 1)."""
    n = a_x.shape[0]
    # Balance the units (m, m/s, N) so that expm needs few squarings; c e^{A t} is invariant.
    scale = np.abs(a_x).sum(axis=0) + np.abs(a_x).sum(axis=1) + 1e-300
    d = 1.0 / np.sqrt(scale)
    d /= d.max()
    a_x = a_x * (1.0 / d)[:, None] * d[None, :]
    c_x = c_x * d
    fine = expm(a_x / q)
    rows = np.empty((q, n))
    row = c_x.copy()
    for k in range(q):
        rows[k] = row
        row = row @ fine
    out = np.empty((t_max * q + 1, n))
    whole = expm(a_x)
    power = np.eye(n)
    for j in range(t_max):
        out[j * q:(j + 1) * q] = rows @ power
        power = power @ whole
    out[t_max * q] = c_x @ power
    return (out / d[None, :]).T


def _convolve_rows(rows: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """Full linear convolution of every row of ``rows`` with ``kernel``, by FFT.

    The same transforms (numpy's and scipy's are both pocketfft), padding (the next fast
    length) and order of operations as ``scipy.signal.fftconvolve(rows, kernel[None, :],
    axes=1)``, hence the same numbers bit for bit (tested), without importing
    ``scipy.signal`` or ``scipy.fft`` (about 0.5 and 0.2 s of start-up).
    """
    full = rows.shape[1] + kernel.shape[0] - 1
    n_fft = next_fast_len(full, real=True)
    sp1 = np.fft.rfft(rows, n_fft, axis=1)
    sp2 = np.fft.rfft(kernel, n_fft)[None, :]
    return np.fft.irfft(sp1 * sp2, n_fft, axis=1)[:, :full]



def jump_tables(kernel: AntiAliasKernel, before: tuple[np.ndarray, np.ndarray],
                after: tuple[np.ndarray, np.ndarray], step_s: float) -> JumpTables:
    """Tables for a jump from system ``before`` to ``after`` ((A_x, c_x) pairs, SI, 1/s).

    Parameters
    ----------
    kernel : AntiAliasKernel
        The filter.
    before, after : tuple of numpy.ndarray
        Augmented frozen systems x' = A_x x, a = c_x . x on either side of the jump.
    step_s : float
        Sample period T in s.
    """
    w, q = kernel.half_width, OVERSAMPLE
    resp = (_responses(after[0] * step_s, after[1], 2 * w, q)
            - _responses(before[0] * step_s, before[1], 2 * w, q))
    # F(x) = int_0^2W h(x - xi) Y(xi) dxi, trapezoid on the fine grid (u(0) = 1/2 weight).
    weights = np.ones(resp.shape[1]) / q
    weights[0] *= 0.5
    weights[-1] *= 0.5
    x = np.arange(-w * q, w * q + 1) / q
    hx = kernel.impulse(x)
    hx /= hx.sum() / q
    full = _convolve_rows(resp * weights, hx)
    # full[:, m] = sum_k Y(k/q) h((m - k)/q - W): x_i = i/q - W for i = 0 .. 2Wq.
    filtered = np.ascontiguousarray(full[:, :2 * w * q + 1])
    response = np.ascontiguousarray(resp[:, :w * q + 1])
    filtered.setflags(write=False)
    response.setflags(write=False)
    return JumpTables(filtered=filtered, response=response, half_width=w, oversample=q)


class BandLimitedStream:
    """Turns sampled a(t) plus its jumps into anti-aliased samples, streaming.

    The producer pushes raw samples (with side channels such as the angle) and the jumps
    inside them, and pops finished samples; a sample is finished once every jump within
    ``half_width`` samples of it is known, so the producer keeps ``lookahead`` samples ahead.
    Any chunking of push/pop gives the same samples.

    Parameters
    ----------
    kernel : AntiAliasKernel or None
        The filter; ``None`` passes samples through unchanged (no look-ahead).
    channels : int
        Number of side channels carried along with the samples.
    """

    def __init__(self, kernel: AntiAliasKernel | None, channels: int = 0) -> None:
        self.kernel = kernel
        self.lookahead = kernel.half_width if kernel is not None else 0
        self._raw = np.empty(0)
        self._side = np.empty((channels, 0))
        self._corr = np.zeros(self.lookahead + 1)

    @property
    def buffered(self) -> int:
        """Samples pushed and not yet popped."""
        return self._raw.shape[0]

    def side(self, channel: int, index: int = 0) -> float:
        """Side channel ``channel`` of buffered sample ``index`` (0: the next to pop)."""
        return float(self._side[channel, index])

    def push(self, samples: np.ndarray, side: np.ndarray) -> int:
        """Append raw samples a(nT) (after-jump value at a jump instant).

        Returns the buffer index of the first of them, the origin for :meth:`add_jumps`.
        """
        base = self._raw.shape[0]
        self._raw = np.concatenate([self._raw, samples])
        self._side = np.concatenate([self._side, np.atleast_2d(side)], axis=1)
        self._corr = np.concatenate([self._corr, np.zeros(samples.shape[0])])
        return base

    def add_jumps(self, tau: np.ndarray, states: np.ndarray, tables: JumpTables) -> None:
        """Add the band-limiting residuals of jumps at buffer positions ``tau`` (samples).

        ``states`` is (n, n_comp): the augmented state x_i at each jump.
        """
        if self.kernel is None or tau.shape[0] == 0:
            return
        KERNELS.add_jump_residuals(self._corr, np.ascontiguousarray(tau, dtype=np.float64),
                   np.ascontiguousarray(states, dtype=np.float64), *tables.polyphase,
                   tables.half_width, tables.oversample)

    def pop(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Remove and return the next ``n`` finished samples and their side channels."""
        if n > self._raw.shape[0]:
            msg = f'pop({n}) with only {self._raw.shape[0]} samples buffered'
            raise ValueError(msg)
        out = self._raw[:n] + self._corr[:n]
        self._corr = self._corr[n:]
        side = self._side[:, :n]
        self._raw = self._raw[n:]
        self._side = self._side[:, n:]
        return out, side
