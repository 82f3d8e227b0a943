"""Variational mode decomposition (VMD), native and fast, with vmdpy as a selectable oracle.

Step 1 of the paper's VMD-FK method (Section 5, Figure 18) decomposes the vibration signal into
K = 7 intrinsic mode functions with penalty factor alpha = 2000 and a zero Lagrange multiplier step
(tau = 0). This module implements that decomposition (Dragomiretskiy & Zosso, 2014) so that it
gives the same modes and centre frequencies as ``vmdpy.VMD`` 0.2 (a port of Zosso's MATLAB
``VMD.m``) for the same ``alpha, tau, K, DC, init, tol``, with the same mirroring, frequency grid,
Gauss-Seidel update order and (absolute) convergence test, but

- without the iteration history (vmdpy keeps ``500 x 2N x K`` complex spectra, about 8 GB at
  N = 65,536, K = 7): memory is O(K N);
- storing only the non-negative half of the spectrum (the negative half is identically zero in
  the references) and running the sweeps in a compiled, vectorised loop over blocks of bins
  (:mod:`gear_diag_node.dsp._vmd_kernels`);
- returning a result of the input's own length N, odd N included (vmdpy drops the last sample);
- returning the iterate at which the stopping test was evaluated (MATLAB ``VMD.m`` does; vmdpy
  returns the one before, an off-by-one of its 0-based port);
- optionally warm-started from the previous window of a sliding analysis.

Frequencies are in cycles/sample (multiply by ``fs_hz`` for Hz), as vmdpy's ``omega``.

References
----------
.. [1] K. Dragomiretskiy and D. Zosso, "Variational Mode Decomposition", IEEE Trans. Signal
   Process. 62(3), 531-544, 2014. doi:10.1109/TSP.2013.2288675
.. [2] V. R. Carvalho, vmdpy 0.2, https://github.com/vrcarva/vmdpy (its issues 6, 7, 12, 16:
   odd-length input loses a sample).
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from typing import Literal

import numpy as np

from gear_diag_node.dsp import fft
from gear_diag_node.dsp.errors import VMDParameterError, VMDSignalError
from gear_diag_node.dsp.kernels import KERNELS
from gear_msgs_py.validation import real_signal

__all__ = [
    'VMD_MIN_LENGTH',
    'ModeSpectra',
    'VMDResult',
    'VMDWarmStart',
    'vmd',
]

#: Shortest signal accepted (samples).
VMD_MIN_LENGTH = 16

#: vmdpy 0.2 hard-codes ``Niter = 500`` and loops ``while n < Niter - 1``: at most 499 sweeps.
_VMDPY_NITER = 500

#: solver='anderson': ADMM sweeps run first, on the references' own path, before the
#: acceleration takes over (they break the symmetry of init=0 and set the modes' competition).
ANDERSON_FIRST_SWEEPS = 10
#: solver='anderson': bins aggregated per bin of the coarse first phase of the acceleration.
ANDERSON_COARSE = 16
#: solver='anderson': an accelerated step may move a centre frequency by at most this many
#: mode bandwidths 1/sqrt(alpha) from the plain step (0.0022 cycles/sample for alpha = 2000).
ANDERSON_MAX_STEP = 0.1
#: solver='anderson': depth (history length) of the Anderson mixing.
ANDERSON_DEPTH = 6
#: solver='anderson': stop when no centre frequency moves by more than this (cycles/sample) in
#: one step of the fixed-point map, 0.7 uHz at fs = 65,536 Hz.
ANDERSON_OMEGA_TOL = 1e-11

Backend = Literal['native', 'vmdpy']
Solver = Literal['admm', 'anderson']


@dataclass(frozen=True, eq=False)
class VMDWarmStart:
    """Initial state for :func:`vmd`, usually the previous window's decomposition.

    Attributes
    ----------
    center_freqs : numpy.ndarray, float64 (K,)
        Initial centre frequencies in cycles/sample, each in [0, 0.5].
    modes : numpy.ndarray, float64 (K, N), or None
        Initial time-domain modes, aligned with the new window's samples. :func:`vmd` mirrors them
        exactly as it mirrors the signal and takes their spectra as the initial ``u_hat``. ``None``
        starts the modes at zero (only the centre frequencies are reused).
    hop : int
        Samples by which ``modes`` were shifted from the window they were computed on
        (informational; see :meth:`VMDResult.warm_start`).

    Notes
    -----
    The Lagrange multiplier is not carried over: it restarts at zero (it stays zero anyway for the
    default ``tau = 0``), because the previous window's multiplier is a spectrum of the previous
    window's reconstruction error, which has no meaning for shifted samples.
    """

    center_freqs: np.ndarray
    modes: np.ndarray | None = None
    hop: int = 0

    def __post_init__(self) -> None:
        freqs = np.array(self.center_freqs, dtype=np.float64, copy=True).reshape(-1)
        freqs.setflags(write=False)
        object.__setattr__(self, 'center_freqs', freqs)
        if self.modes is not None:
            modes = np.array(self.modes, dtype=np.float64, copy=True)
            modes.setflags(write=False)
            object.__setattr__(self, 'modes', modes)

    def shifted(self, hop: int) -> VMDWarmStart:
        """The state for a window starting ``hop`` samples later in the same stream.

        The modes are shifted left by ``hop`` samples and the ``hop`` new samples at the end
        start at zero; with ``hop >=`` the window length (or no modes) only the centre
        frequencies are kept. ``hop`` of the result adds up the shifts.

        Raises
        ------
        VMDParameterError
            If ``hop`` is not an integer >= 0.
        """
        try:
            hop = operator.index(hop)
        except TypeError as err:
            msg = f'hop={hop!r} must be an integer number of samples >= 0.'
            raise VMDParameterError(msg) from err
        if hop < 0:
            msg = f'hop={hop} must be >= 0 samples.'
            raise VMDParameterError(msg)
        if self.modes is None or hop >= self.modes.shape[1]:
            return VMDWarmStart(center_freqs=self.center_freqs, modes=None, hop=self.hop + hop)
        n = self.modes.shape[1]
        shifted = np.zeros_like(self.modes)
        shifted[:, : n - hop] = self.modes[:, hop:]
        return VMDWarmStart(center_freqs=self.center_freqs, modes=shifted, hop=self.hop + hop)


@dataclass(frozen=True, eq=False)
class ModeSpectra:
    r"""The modes as the native solver holds them: real amplitudes of the mirrored spectrum.

    The solver works on the non-negative bins ``j = 0 .. N-1`` of the mirrored signal (length
    ``T = 2N``), where every spectrum is the mirror's phase times a real amplitude, the
    DCT-II of the time-domain signal (:func:`_vmd_native`). Mode ``k`` in the time domain is

    .. math:: u_k[n] = \frac{1}{T}\,\mathrm{DCT_{III}}(a_k)[n] + \nu_k\,\sigma[n]/T,
       \qquad \sigma[n] = (-1)^{n + \lfloor N/2 \rfloor},

    the second term being the references' Nyquist quirk (``nu_k`` is the highest positive
    bin's amplitude times the cosine of its mirror phase). Inner products of such signals
    need no inverse transform: with the DCT-II ``f = DCT_II(x)`` (scipy's unnormalised one),
    :math:`\sum_n \mathrm{DCT_{III}}(a)[n]\,x[n] = a \cdot f - a_0 f_0 / 2` (the DCT-III
    is the transpose of the DCT-II with its first column halved), which is how
    :meth:`correlations` gets the correlation of every mode with the decomposed signal in
    one pass over the amplitudes, and :meth:`synthesise` transforms only what is asked for
    (the sum of the selected modes: one DCT-III instead of K).

    Attributes
    ----------
    amplitudes : numpy.ndarray, float64 (K, N)
        Real amplitudes ``a_k`` of the modes on the non-negative bins, in the signal's unit
        times samples.
    nyquist : numpy.ndarray, float64 (K,)
        ``nu_k``.
    signal_dct : numpy.ndarray, float64 (N,)
        ``DCT_II`` of the decomposed signal.
    """

    amplitudes: np.ndarray
    nyquist: np.ndarray
    signal_dct: np.ndarray

    def __post_init__(self) -> None:
        for arr in (self.amplitudes, self.nyquist, self.signal_dct):
            arr.setflags(write=False)

    @property
    def n_samples(self) -> int:
        """Samples N of the decomposed signal."""
        return int(self.amplitudes.shape[1])

    def synthesise(self, rows: tuple[int, ...] | None = None, *,
                   summed: bool = False) -> np.ndarray:
        """Time-domain modes ``rows`` (default all), ``(len(rows), N)``, or their sum ``(N,)``.

        The sum is the DCT-III of the summed amplitudes (the transform is linear): equal to
        the sum of the modes to rounding (about 1e-16 of their scale).
        """
        n = self.n_samples
        index = list(range(self.amplitudes.shape[0]) if rows is None else rows)
        a, nyq = self.amplitudes[index], self.nyquist[index]
        if summed:
            a, nyq = a.sum(axis=0, keepdims=True), nyq.sum(keepdims=True)
        inv_t = 1.0 / (2 * n)
        out = fft.dct(a, type=3, axis=-1)
        out *= inv_t
        out += nyq[:, None] * (inv_t * _alternating(n))
        return out[0] if summed else out

    def correlations(self) -> np.ndarray:
        """Pearson correlation of each mode with the decomposed signal, ``(K,)``.

        From the amplitudes alone (see the class docstring): a mode with no variance gets 0,
        as :func:`gear_diag_node.dsp.selection.imf_correlations` gives it.
        """
        a, f, nyq = self.amplitudes, self.signal_dct, self.nyquist
        n = self.n_samples
        q = _alternating_dct(n)
        # <DCT_III(a), y> = a . DCT_II(y) - a_0 DCT_II(y)_0 / 2, row by row.
        a_f = a @ f - 0.5 * a[:, 0] * f[0]
        a_q = a @ q - 0.5 * a[:, 0] * q[0]
        a_a = np.einsum('ij,ij->i', a, a) - 0.5 * a[:, 0] * a[:, 0]
        inv_t = 1.0 / (2 * n)
        # Time-domain sums, products and energies of u_k = (DCT_III(a_k) + nu_k sigma) / T and
        # x = DCT_III(f) / (2N); sigma = DCT_III(q) / (2N), sum(sigma^2) = N.
        sum_x = 0.5 * f[0]
        sum_u = inv_t * (n * a[:, 0] + 0.5 * nyq * q[0])
        u_x = inv_t * (a_f + nyq * (float(q @ f) - 0.5 * q[0] * f[0]) / (2 * n))
        u_u = inv_t * inv_t * (2 * n * a_a + 2.0 * nyq * a_q + nyq * nyq * n)
        x_x = (float(f @ f) - 0.5 * f[0] * f[0]) / (2 * n)
        cov = u_x - sum_u * sum_x / n
        var_u = u_u - sum_u * sum_u / n
        var_x = x_x - sum_x * sum_x / n
        denom = np.sqrt(np.maximum(var_u, 0.0) * max(var_x, 0.0))
        # A mode whose variance is rounding of its energy (constant or empty) has none.
        tiny = 1e-24 * np.maximum(u_u, np.finfo(float).tiny)
        with np.errstate(divide='ignore', invalid='ignore'):
            r = cov / denom
        return np.where((denom > 0) & (var_u > tiny), np.clip(r, -1.0, 1.0), 0.0)


@lru_cache(maxsize=4)
def _alternating(n: int) -> np.ndarray:
    """``sigma[n] = (-1)**(n + N // 2)``, the Nyquist quirk's pattern (read-only)."""
    sigma = np.where((np.arange(n) + n // 2) % 2 == 0, 1.0, -1.0)
    sigma.setflags(write=False)
    return sigma


@lru_cache(maxsize=4)
def _alternating_dct(n: int) -> np.ndarray:
    """DCT-II of :func:`_alternating` (read-only)."""
    q = fft.dct(_alternating(n), type=2)
    q.setflags(write=False)
    return q


@dataclass(frozen=True, eq=False)
class VMDResult:
    """Result of :func:`vmd`.

    Attributes
    ----------
    modes : numpy.ndarray, float64 (K, N)
        The modes u_k in the input's length N (odd N too), in the signal's unit. Their sum
        approximates the signal (exactly only in the limit of a converged run with tau > 0).
        Native backend: synthesised from :attr:`spectra` on first access (then kept).
    center_freqs : numpy.ndarray, float64 (K,)
        Centre frequencies omega_k in cycles/sample (vmdpy's final ``omega`` row); in Hz:
        ``center_freqs * fs_hz``.
    n_iter : int
        ADMM sweeps that produced ``modes`` (for the vmdpy backend: vmdpy's ``len(omega) - 1``,
        because vmdpy returns the iterate before the last one it computed).
    converged : bool
        The stopping test ``u_diff <= tol`` was met before the sweep limit.
    u_diff : float
        The convergence measure at the last sweep, ``eps + (1/T) sum_k ||u_k^n - u_k^(n-1)||^2``
        over the mirrored length ``T``; NaN for the vmdpy backend (not exposed by vmdpy).
    backend : str
        ``'native'`` or ``'vmdpy'``.
    n_map_evals : int
        ``solver='anderson'``: evaluations of the fixed-point map of the centre frequencies, on
        the coarse bins (1/16 of the bins) and then on the exact ones (one pass over all bins,
        about 2.5 sweeps' time); 0 for ``solver='admm'``.
    spectra : ModeSpectra or None
        Native backend: the modes as the solver holds them (correlations and sums of modes
        without synthesising every mode); None for the vmdpy backend.
    time_modes : numpy.ndarray or None
        vmdpy backend: its modes (``modes`` returns them); None for the native backend.
    """

    center_freqs: np.ndarray
    n_iter: int
    converged: bool
    u_diff: float = math.nan
    backend: str = 'native'
    n_map_evals: int = 0
    spectra: ModeSpectra | None = field(default=None, repr=False)
    time_modes: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if (self.spectra is None) == (self.time_modes is None):
            msg = 'VMDResult needs exactly one of spectra (native) and time_modes (vmdpy)'
            raise VMDParameterError(msg)
        for arr in (self.center_freqs, self.time_modes):
            if arr is not None and arr.flags.writeable:
                arr.setflags(write=False)

    @cached_property
    def modes(self) -> np.ndarray:
        """The time-domain modes, ``(K, N)`` float64, read-only (see the class docstring)."""
        if self.time_modes is not None:
            return self.time_modes
        modes = self.spectra.synthesise()
        modes.setflags(write=False)
        return modes

    @property
    def K(self) -> int:  # noqa: N802 - the paper's and vmdpy's name for the mode count
        """Number of modes."""
        return int(self.center_freqs.shape[0])

    def warm_start(self, hop: int = 0) -> VMDWarmStart:
        """State to initialise the next window of a sliding analysis.

        Parameters
        ----------
        hop : int, optional
            Samples the next window starts after this one (``0``: the same samples, e.g. to refine
            with a smaller ``tol``). The modes are shifted left by ``hop`` samples, the ``hop`` new
            samples at the end start at zero, and :func:`vmd` mirrors and Fourier-transforms them;
            with ``hop >= N`` nothing overlaps and only the centre frequencies are reused.

        Returns
        -------
        VMDWarmStart
        """
        return VMDWarmStart(center_freqs=self.center_freqs, modes=self.modes).shifted(hop)


def vmd(
    signal: np.ndarray,
    *,
    alpha: float = 2000.0,
    tau: float = 0.0,
    K: int = 7,  # noqa: N803 - the paper's and vmdpy's name
    DC: bool = False,  # noqa: N803
    init: int = 1,
    tol: float = 1e-7,
    max_iter: int = 500,
    warm_start: VMDWarmStart | None = None,
    backend: Backend = 'native',
    seed: int | None = None,
    relative_tol: bool = False,
    init_modes: Literal['zero', 'fixed_point'] = 'zero',
    solver: Solver = 'admm',
) -> VMDResult:
    r"""Decompose a real signal into K band-limited modes (Dragomiretskiy & Zosso 2014).

    Solves :math:`\min \sum_k \|\partial_t[(\delta + j/\pi t) * u_k] e^{-j\omega_k t}\|_2^2`
    subject to :math:`\sum_k u_k = f` by ADMM: each sweep updates, for k = 1..K in order,

    .. math::
        \hat u_k(\omega) \leftarrow \frac{\hat f(\omega) - \sum_{i<k}\hat u_i^{n+1}(\omega)
        - \sum_{i>k}\hat u_i^{n}(\omega) - \hat\lambda^n(\omega)/2}{1 + \alpha(\omega -
        \omega_k^n)^2}, \qquad
        \omega_k \leftarrow \frac{\int_0^{1/2} \omega |\hat u_k(\omega)|^2 d\omega}
        {\int_0^{1/2} |\hat u_k(\omega)|^2 d\omega},

    then :math:`\hat\lambda \leftarrow \hat\lambda + \tau(\sum_k \hat u_k - \hat f)`, on the
    non-negative frequencies of the signal mirrored by half its length at each end
    (T = 2N bins, spacing 1/T cycles/sample). Conventions (the alpha scale, the sign of lambda,
    the absolute stopping test) are those of Zosso's ``VMD.m`` and vmdpy, so the same ``alpha``
    and ``tol`` mean the same thing; MATLAB's Signal Processing Toolbox ``vmd`` scales alpha
    differently.

    Parameters
    ----------
    signal : array_like, 1-D, real, finite
        The signal, at least :data:`VMD_MIN_LENGTH` samples. Any length, odd included.
    alpha : float, optional
        Bandwidth penalty (> 0); larger gives narrower modes. The paper uses 2000.
    tau : float, optional
        Dual-ascent step (>= 0); 0 (the paper's choice) gives a noise-tolerant decomposition that
        does not enforce ``sum(modes) == signal``.
    K : int, optional
        Number of modes (>= 1). The paper uses 7.
    DC : bool, optional
        Hold the first mode's centre frequency at 0 (0/1 accepted, as in vmdpy).
    init : {0, 1, 2}, optional
        Initial centre frequencies: 0 all zero, 1 uniform ``0.5 k / K`` (k = 0..K-1), 2 random,
        log-uniform in [1/N, 0.5) and sorted (vmdpy's rule; reproducible with ``seed``). Ignored
        for the frequencies when ``warm_start`` is given.
    tol : float, optional
        Stopping tolerance (> 0) on ``u_diff``, an absolute measure in (signal unit)^2 -
        rescale it with the signal's power (the paper states a relative criterion; the
        reference codes, and this one, use the absolute one).
    max_iter : int, optional
        Maximum number of ADMM sweeps (>= 1). vmdpy has a fixed cap of 499 sweeps (``Niter =
        500``) and returns the 498th; the vmdpy backend accepts only the default 500.
    warm_start : VMDWarmStart, optional
        Initial modes and centre frequencies, e.g. ``previous_result.warm_start(hop)``. Must have
        K centre frequencies and, if it has modes, shape (K, N).
    backend : {'native', 'vmdpy'}, optional
        ``'native'`` (default): this implementation. ``'vmdpy'``: call ``vmdpy.VMD`` (slow, about
        8 GB at N = 65,536 and K = 7); an odd-length signal is padded by repeating its last
        sample (the half-sample-symmetric continuation that vmdpy's mirror applies anyway) and
        the extra output sample is cut, instead of vmdpy silently dropping the last input
        sample. No warm start.
    seed : int, optional
        Seed of the random centre frequencies for ``init=2``: ``numpy.random.RandomState(seed)``,
        the same stream vmdpy draws from after ``numpy.random.seed(seed)``, so both backends
        start alike (the vmdpy backend seeds the global generator and restores its state).
        Without a seed ``init=2`` is not reproducible.
    relative_tol : bool, optional
        ``False`` (default, the references): stop when ``u_diff <= tol``, absolute, so the
        same ``tol`` stops a signal 10 times stronger 100 times later in relative terms.
        ``True``: stop when ``u_diff <= tol * E_f`` with ``E_f = (1/T) sum |f_hat|^2`` over
        the same non-negative bins, the value ``u_diff`` takes for modes that change by the
        whole signal (half the energy of the mirrored signal, ``N * rms^2``): the test is
        then invariant to the signal's scale, like the relative criterion of
        Dragomiretskiy & Zosso's paper. Native backend only.
    init_modes : {'zero', 'fixed_point'}, optional
        Initial mode spectra when ``warm_start`` has no modes (or with no warm start):
        ``'zero'`` (default, the references). ``'fixed_point'``: the fixed point of the mode
        update for the initial centre frequencies, bin by bin (see Notes): where the ADMM's
        Gauss-Seidel sweeps would converge if the centre frequencies stayed put, so the sweeps
        only have to move the centre frequencies. A tracking VMD warm-started from the
        previous window's centre frequencies this way needs no time-domain modes (no
        alignment of shifted windows, no zero-filled new samples). Native backend only.
    solver : {'admm', 'anderson'}, optional
        ``'admm'`` (default): the references' sweeps until ``u_diff <= tol`` or ``max_iter``.
        ``'anderson'`` (tau = 0 only): the fixed point of those sweeps, found in far fewer
        passes over the spectrum (see Notes): :data:`ANDERSON_FIRST_SWEEPS` ADMM sweeps, then
        safeguarded Anderson acceleration of the centre frequencies' fixed-point map (at most
        ``max_iter`` evaluations) until no centre frequency moves by more than
        :data:`ANDERSON_OMEGA_TOL`, then the modes of that fixed point and one more ADMM sweep,
        whose ``u_diff`` is reported and tested against ``tol``: it is the references' own
        stopping test, evaluated at the returned iterate. Where the references converge
        (``u_diff <= tol`` within their 499 sweeps), their iterate is a point on the way to
        this fixed point and agrees with it to their ``tol``. Native backend only.

    Returns
    -------
    VMDResult
        Modes (K, N), centre frequencies (K,), sweeps, convergence flag.

    Raises
    ------
    VMDSignalError
        The signal is not 1-D, not real, too short, or not finite; a warm start does not fit.
    VMDParameterError
        A parameter is out of range (the message names it, its value and the range).

    Notes
    -----
    Odd N: the native backend mirrors ``N // 2`` samples on the left and ``N - N // 2`` on the
    right, so the mirrored length is always ``T = 2N`` and the frequency grid is the references'
    ``k / T``; for even N this is exactly their mirror.

    Output reconstruction follows the references, including their Nyquist quirk (the bin at
    -1/2 receives the conjugate of the highest positive bin). The first mode's centroid is
    computed over bins 0 .. T/2 - 1 like theirs. A mode whose spectrum is all zero keeps its
    previous centre frequency (the references produce NaN there).

    Fixed point of the mode update: with tau = 0 and the centre frequencies held, the update
    :math:`\hat u_k = w_k (\hat f - \sum_{i \ne k} \hat u_i)`,
    :math:`w_k = 1 / (1 + \alpha (\omega - \omega_k)^2)`, is a K x K linear system per bin
    whose solution is :math:`\hat u_k = \hat f\, g_k / (1 + \sum_j g_j)` with
    :math:`g_k = w_k / (1 - w_k) = 1 / (\alpha (\omega - \omega_k)^2)` (the bin at
    :math:`\omega_k` goes to mode k entirely).

    Accelerated solver: with tau = 0 the modes at a fixed point are the closed form above for
    the fixed point's centre frequencies, so the fixed point is the K-dimensional solution of
    :math:`\omega = G(\omega)`, G the centroids of the closed-form modes. G is one
    majorise-minimise step of :math:`\Phi(\omega) = \sum_j \hat f_j^2 / (1 + \sum_k g_k)`,
    the VMD functional minimised over the modes, and ADMM sweeps near convergence follow G's
    slow iteration. Anderson acceleration (Walker & Ni 2011) of G, used only where it keeps the
    order of the centre frequencies and does not increase :math:`\Phi`, reaches the same fixed
    point in tens of evaluations instead of hundreds of sweeps
    (:func:`~gear_diag_node.dsp._vmd_kernels.anderson_fixed_point`).

    Memory: the mode spectra (N x K real amplitudes: the mirrored signal's spectra all carry one
    known phase per bin), four length-N real work vectors, the (K, N) output and one complex
    spectrum row during the inverse FFTs; nothing per iteration.

    Examples
    --------
    >>> import numpy as np
    >>> n = np.arange(4096)
    >>> x = np.cos(2 * np.pi * 0.01 * n) + 0.5 * np.cos(2 * np.pi * 0.2 * n)
    >>> res = vmd(x, K=2, alpha=2000.0)
    >>> res.modes.shape
    (2, 4096)
    >>> np.round(res.center_freqs, 3)
    array([0.01, 0.2 ])
    """
    x = _validate_signal(signal)
    n = x.shape[0]
    alpha = _positive_float('alpha', alpha)
    tau = _nonneg_float('tau', tau)
    tol = _positive_float('tol', tol)
    k_modes = _int_at_least('K', K, 1)
    max_iter = _int_at_least('max_iter', max_iter, 1)
    if not isinstance(DC, (bool, np.bool_, int, np.integer)) or DC not in (0, 1):
        msg = f'DC={DC!r} must be a bool (or 0/1, as vmdpy accepts).'
        raise VMDParameterError(msg)
    dc = bool(DC)
    if isinstance(init, (bool, np.bool_)) or init not in (0, 1, 2):
        msg = f'init={init!r} must be 0 (zero), 1 (uniform) or 2 (random) centre frequencies.'
        raise VMDParameterError(msg)
    init = int(init)
    if seed is not None:
        seed = _int_at_least('seed', seed, 0)
    if backend not in ('native', 'vmdpy'):
        msg = f"backend={backend!r} must be 'native' or 'vmdpy'."
        raise VMDParameterError(msg)
    if warm_start is not None:
        _validate_warm_start(warm_start, k_modes, n)
    if not isinstance(relative_tol, (bool, np.bool_)):
        msg = f'relative_tol={relative_tol!r} must be a bool.'
        raise VMDParameterError(msg)
    if init_modes not in ('zero', 'fixed_point'):
        msg = f"init_modes={init_modes!r} must be 'zero' or 'fixed_point'."
        raise VMDParameterError(msg)
    if solver not in ('admm', 'anderson'):
        msg = f"solver={solver!r} must be 'admm' or 'anderson'."
        raise VMDParameterError(msg)
    if solver == 'anderson' and tau != 0.0:
        msg = (f"solver='anderson' needs tau=0 (got tau={tau!r}): its fixed-point map is that "
               'of the tau = 0 mode update.')
        raise VMDParameterError(msg)

    if backend == 'vmdpy':
        if relative_tol or init_modes != 'zero' or solver != 'admm':
            msg = ('relative_tol, init_modes and solver are not supported by the vmdpy backend '
                   '(it starts from zero modes, sweeps, and its test is absolute).')
            raise VMDParameterError(msg)
        if warm_start is not None:
            msg = 'warm_start is not supported by the vmdpy backend (it always starts cold).'
            raise VMDParameterError(msg)
        if max_iter != _VMDPY_NITER:
            msg = (
                f'max_iter={max_iter} is not supported by the vmdpy backend: vmdpy fixes it at '
                f'{_VMDPY_NITER}.'
            )
            raise VMDParameterError(msg)
        return _vmd_vmdpy(x, alpha, tau, k_modes, dc, init, tol, seed)
    return _vmd_native(x, alpha, tau, k_modes, dc, init, tol, max_iter, warm_start, seed,
                       bool(relative_tol), init_modes == 'fixed_point', solver == 'anderson')


def _mirror(x: np.ndarray) -> tuple[np.ndarray, int]:
    """Half-sample-symmetric extension to length 2N; returns it and the left extension length.

    For even N this is the references' ``[flip(f[:N/2]), f, flip(f[N/2:])]``; for odd N the right
    side takes one sample more so that the length (hence the frequency grid) stays 2N.
    """
    n = x.shape[-1]
    left = n // 2
    right = n - left
    out = np.empty(x.shape[:-1] + (2 * n,), dtype=np.float64)
    # n >= VMD_MIN_LENGTH, so both slices are non-empty and the stop index n - right - 1 >= 0.
    out[..., :left] = x[..., left - 1 :: -1]
    out[..., left : left + n] = x
    out[..., left + n :] = x[..., : n - right - 1 : -1]
    return out, left


def _initial_omega(k_modes: int, init: int, n: int, seed: int | None) -> np.ndarray:
    if init == 1:
        return (0.5 / k_modes) * np.arange(k_modes, dtype=np.float64)
    if init == 2:
        fs = 1.0 / n
        rnd = np.random.RandomState(seed).rand(1, k_modes)  # vmdpy's stream
        return np.sort(np.exp(np.log(fs) + (np.log(0.5) - np.log(fs)) * rnd)).reshape(-1)
    return np.zeros(k_modes, dtype=np.float64)


def _mirror_phase(m_bins: int, left: int, t_len: int) -> np.ndarray:
    """Unit phase of the mirrored signal's spectrum on bins ``0 .. m_bins-1``.

    :func:`_mirror` is symmetric about sample ``c = left - 1/2`` (circularly, period ``T``), so
    its DFT is ``exp(-2 pi i j c / T)`` times a real number (a DCT-II of the signal). The angle
    ``pi j (2 left - 1) / T`` is reduced modulo ``2 pi`` in exact integer arithmetic first.
    """
    j = np.arange(m_bins, dtype=np.int64)
    turns = (j * (2 * left - 1)) % (2 * t_len)
    return np.exp((-np.pi / t_len) * turns.astype(np.float64) * 1j)


def _amplitude(spec: np.ndarray, phase: np.ndarray) -> np.ndarray:
    """Real amplitude ``Re(spec / phase)`` of spectra carrying the mirror's phase (C-contiguous).

    The imaginary remainder is rounding (about 1e-16 of the largest bin).
    """
    return np.ascontiguousarray(
        spec.real * phase.real + spec.imag * phase.imag, dtype=np.float64)


def _nyquist_cos(m_bins: int, left: int, t_len: int) -> float:
    """Real part of the mirror phase on the highest positive bin (exact angle reduction)."""
    turns = ((m_bins - 1) * (2 * left - 1)) % (2 * t_len)
    return math.cos(math.pi * turns / t_len)


def coarse_bins(power: np.ndarray, freq: np.ndarray, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Aggregate ``width`` consecutive bins: power sums at their power-weighted mean frequencies.

    :func:`fixed_point_map` weighs the power with functions of the frequency that vary on the
    scale of the modes' bandwidth ``1 / sqrt(alpha)``; at the power-weighted mean frequency of a
    group the first-order error of evaluating them once per group cancels.
    """
    m_c = power.shape[0] // width
    p = power[: m_c * width].reshape(m_c, width)
    fr = freq[: m_c * width].reshape(m_c, width)
    pc = p.sum(axis=1)
    mc = (p * fr).sum(axis=1)
    frc = np.where(pc > 0.0, mc / np.where(pc > 0.0, pc, 1.0), fr.mean(axis=1))
    if m_c * width < power.shape[0]:
        tail_p = power[m_c * width:]
        tail_f = freq[m_c * width:]
        pc = np.append(pc, tail_p)
        frc = np.append(frc, tail_f)
    return np.ascontiguousarray(pc), np.ascontiguousarray(frc)


def _vmd_native(
    x: np.ndarray,
    alpha: float,
    tau: float,
    k_modes: int,
    dc: bool,
    init: int,
    tol: float,
    max_iter: int,
    warm_start: VMDWarmStart | None,
    seed: int | None,
    relative_tol: bool = False,
    fixed_point: bool = False,
    anderson: bool = False,
) -> VMDResult:
    n = x.shape[0]
    t_len = 2 * n
    m_bins = n  # non-negative bins 0 .. T/2 - 1 (the references zero the rest)
    left = n // 2
    inv_t = 1.0 / t_len
    # The mirror (_mirror) is the even extension [x, flip(x)] rotated by `left` samples, so its
    # DFT on bin j is the mirror phase (_mirror_phase) times the DCT-II of x: the kernels work
    # on those real amplitudes, and one length-N DCT replaces the length-2N FFT and the rotation.
    f = fft.dct(x, type=2)
    with np.errstate(over='ignore', invalid='ignore'):
        energy = float(np.dot(f, f))
    if not math.isfinite(energy):
        # Finite samples whose spectral power overflows float64: the sweeps would turn the
        # modes into NaN and the accelerated solver's least-squares step would fail.
        msg = (f'signal power overflows float64 (max |x| = {float(np.max(np.abs(x))):.3g} '
               f'over {n} samples); scale the signal (e.g. to m/s^2) below about 1e150 / N.')
        raise VMDSignalError(msg)

    if warm_start is not None:
        omega = np.array(warm_start.center_freqs, dtype=np.float64)
        if warm_start.modes is not None:
            u = fft.dct(warm_start.modes, type=2, axis=-1)
        else:
            u = np.zeros((k_modes, m_bins))
    else:
        u = np.zeros((k_modes, m_bins))
        omega = _initial_omega(k_modes, init, n, seed)
    if dc:
        omega[0] = 0.0
    if fixed_point and (warm_start is None or warm_start.modes is None):
        KERNELS.fixed_point_modes(f, omega, alpha, inv_t, u)
    # The accumulator enters the first sweep as the sum of modes 0..K-2 (see the kernel); for a
    # cold start that is exactly zero, like the references' scalar start.
    s = u[: k_modes - 1].sum(axis=0) if k_modes > 1 else np.zeros(m_bins)
    lam = np.zeros(m_bins)
    if relative_tol:
        # u_diff of a change by the whole signal: the scale of the relative test.
        tol = tol * float(np.dot(f, f)) * inv_t
    g = f.copy()  # f_hat - lambda/2 with lambda = 0

    n_iter = 0
    n_evals = 0
    if fixed_point and (warm_start is None or warm_start.modes is None):
        # The first sweep leaves modes at their fixed point unchanged (u_diff ~ eps) and only
        # then moves the centre frequencies: never stop on it.
        n_iter, u_diff = KERNELS.admm_sweeps(f, g, u, s, lam, omega, alpha, tau, dc, -1.0, 1,
                                             inv_t)
    # The products of K penalties a_k <= alpha / 4 in the fixed-point map must not overflow.
    accelerate = anderson and k_modes * math.log10(max(alpha / 4.0, 1.0)) < 250.0
    if accelerate:
        first = max(0, min(ANDERSON_FIRST_SWEEPS, max_iter - 1) - n_iter)
        if first:
            more, u_diff = KERNELS.admm_sweeps(f, g, u, s, lam, omega, alpha, tau, dc, -1.0,
                                               first, inv_t)
            n_iter += more
        power = f * f
        freq = np.arange(m_bins) * inv_t  # exactly the sweeps' j / T
        # Most of the way on bins aggregated by ANDERSON_COARSE (cheap, and a fixed point a
        # little off the exact one), then on the exact bins from there.
        coarse_p, coarse_f = coarse_bins(power, freq, ANDERSON_COARSE)
        max_step = ANDERSON_MAX_STEP / math.sqrt(alpha)
        hist_dx = np.zeros((ANDERSON_DEPTH, k_modes))
        hist_dr = np.zeros((ANDERSON_DEPTH, k_modes))
        n_coarse, _, n_hist = KERNELS.anderson_fixed_point(
            coarse_p, coarse_f, omega, alpha, dc, ANDERSON_OMEGA_TOL, max_iter, max_step,
            hist_dx, hist_dr, 0,
        )  # fmt: skip
        del coarse_p, coarse_f
        # On the exact bins, starting with the coarse run's secant history.
        n_evals, _, _ = KERNELS.anderson_fixed_point(
            power, freq, omega, alpha, dc, ANDERSON_OMEGA_TOL, max_iter, max_step,
            hist_dx, hist_dr, n_hist,
        )  # fmt: skip
        n_evals += n_coarse
        del power, freq
        # The modes of that fixed point, and one ADMM sweep from them: the references' own
        # stopping test evaluated at the returned iterate.
        KERNELS.fixed_point_modes(f, omega, alpha, inv_t, u)
        s = u[: k_modes - 1].sum(axis=0) if k_modes > 1 else np.zeros(m_bins)
        more, u_diff = KERNELS.admm_sweeps(f, g, u, s, lam, omega, alpha, tau, dc, -1.0, 1,
                                           inv_t)
        n_iter += more
    elif n_iter < max_iter:
        more, u_diff = KERNELS.admm_sweeps(f, g, u, s, lam, omega, alpha, tau, dc, tol,
                                           max_iter - n_iter, inv_t)
        n_iter += more
    del g, s, lam

    # Back to the time domain (ModeSpectra.synthesise, when asked): irfft of phase * u over
    # T = 2N, cut to the signal, is the DCT-III of u (scaled by 1/T) plus the references'
    # Nyquist quirk (the -1/2 bin gets the conjugate of the highest positive bin: irfft keeps
    # its real part, (-1)^(n + left) times the amplitude).
    nyq = u[:, m_bins - 1] * _nyquist_cos(m_bins, left, t_len)
    return VMDResult(
        spectra=ModeSpectra(amplitudes=u, nyquist=nyq, signal_dct=f),
        center_freqs=omega,
        n_iter=int(n_iter),
        converged=bool(u_diff <= tol),
        u_diff=float(u_diff),
        backend='native',
        n_map_evals=int(n_evals),
    )


def _vmd_vmdpy(
    x: np.ndarray,
    alpha: float,
    tau: float,
    k_modes: int,
    dc: bool,
    init: int,
    tol: float,
    seed: int | None,
) -> VMDResult:
    from vmdpy import VMD

    n = x.shape[0]
    # vmdpy drops the last sample of an odd-length input; pad by repeating it instead.
    padded = np.append(x, x[-1]) if n % 2 else x
    state = None
    if init == 2 and seed is not None:
        state = np.random.get_state()  # noqa: NPY002 - vmdpy draws from the legacy global state
        np.random.seed(seed)  # noqa: NPY002
    try:
        u, _, omega = VMD(padded, alpha, tau, k_modes, dc, init, tol)
    finally:
        if state is not None:
            np.random.set_state(state)  # noqa: NPY002
    n_sweeps = int(omega.shape[0])
    modes = np.ascontiguousarray(u[:, :n], dtype=np.float64)
    return VMDResult(
        time_modes=modes,
        center_freqs=np.array(omega[-1], dtype=np.float64),
        n_iter=n_sweeps - 1,
        converged=n_sweeps < _VMDPY_NITER - 1,
        u_diff=math.nan,
        backend='vmdpy',
    )


def _validate_signal(signal: object) -> np.ndarray:
    return real_signal(signal, min_length=VMD_MIN_LENGTH, error=VMDSignalError)


def _validate_warm_start(ws: object, k_modes: int, n: int) -> None:
    if not isinstance(ws, VMDWarmStart):
        msg = f'warm_start must be a VMDWarmStart (e.g. result.warm_start()); got {type(ws)}.'
        raise VMDParameterError(msg)
    freqs = ws.center_freqs
    if freqs.shape != (k_modes,):
        msg = f'warm_start.center_freqs has shape {freqs.shape}; expected ({k_modes},) for K.'
        raise VMDSignalError(msg)
    if not np.all(np.isfinite(freqs)) or np.any(freqs < 0.0) or np.any(freqs > 0.5):
        msg = f'warm_start.center_freqs={freqs!r} must be finite and in [0, 0.5] cycles/sample.'
        raise VMDSignalError(msg)
    if ws.modes is not None:
        if ws.modes.shape != (k_modes, n):
            msg = (
                f'warm_start.modes has shape {ws.modes.shape}; expected (K, N) = '
                f'({k_modes}, {n}) for this signal.'
            )
            raise VMDSignalError(msg)
        if not np.all(np.isfinite(ws.modes)):
            msg = 'warm_start.modes must be finite.'
            raise VMDSignalError(msg)


def _positive_float(name: str, value: object) -> float:
    v = _as_float(name, value)
    if not (math.isfinite(v) and v > 0.0):
        msg = f'{name}={value!r} must be finite and > 0.'
        raise VMDParameterError(msg)
    return v


def _nonneg_float(name: str, value: object) -> float:
    v = _as_float(name, value)
    if not (math.isfinite(v) and v >= 0.0):
        msg = f'{name}={value!r} must be finite and >= 0.'
        raise VMDParameterError(msg)
    return v


def _as_float(name: str, value: object) -> float:
    if isinstance(value, (bool, np.bool_)):
        msg = f'{name}={value!r} must be a real number, not a bool.'
        raise VMDParameterError(msg)
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as err:
        msg = f'{name}={value!r} must be a real number.'
        raise VMDParameterError(msg) from err


def _int_at_least(name: str, value: object, low: int) -> int:
    if isinstance(value, (bool, np.bool_)):
        msg = f'{name}={value!r} must be an integer >= {low}, not a bool.'
        raise VMDParameterError(msg)
    try:
        v = operator.index(value)  # type: ignore[arg-type]
    except TypeError as err:
        msg = f'{name}={value!r} must be an integer >= {low}.'
        raise VMDParameterError(msg) from err
    if v < low:
        msg = f'{name}={v} must be an integer >= {low}.'
        raise VMDParameterError(msg)
    return v
