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
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.fft

from gear_diag_node.dsp._vmd_kernels import admm_sweeps, fixed_point_modes
from gear_diag_node.dsp.errors import VMDParameterError, VMDSignalError
from gear_msgs_py.validation import real_signal

__all__ = [
    'VMD_MIN_LENGTH',
    'VMDResult',
    'VMDWarmStart',
    'vmd',
]

#: Shortest signal accepted (samples).
VMD_MIN_LENGTH = 16

#: vmdpy 0.2 hard-codes ``Niter = 500`` and loops ``while n < Niter - 1``: at most 499 sweeps.
_VMDPY_NITER = 500

Backend = Literal['native', 'vmdpy']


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
class VMDResult:
    """Result of :func:`vmd`.

    Attributes
    ----------
    modes : numpy.ndarray, float64 (K, N)
        The modes u_k in the input's length N (odd N too), in the signal's unit. Their sum
        approximates the signal (exactly only in the limit of a converged run with tau > 0).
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
    """

    modes: np.ndarray
    center_freqs: np.ndarray
    n_iter: int
    converged: bool
    u_diff: float = math.nan
    backend: str = 'native'

    def __post_init__(self) -> None:
        for name in ('modes', 'center_freqs'):
            arr = getattr(self, name)
            if arr.flags.writeable:
                arr.setflags(write=False)

    @property
    def K(self) -> int:  # noqa: N802 - the paper's and vmdpy's name for the mode count
        """Number of modes."""
        return int(self.modes.shape[0])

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

    if backend == 'vmdpy':
        if relative_tol or init_modes != 'zero':
            msg = ('relative_tol and init_modes are not supported by the vmdpy backend (it '
                   'starts from zero modes and its test is absolute).')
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
                       bool(relative_tol), init_modes == 'fixed_point')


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
) -> VMDResult:
    n = x.shape[0]
    t_len = 2 * n
    m_bins = n  # non-negative bins 0 .. T/2 - 1 (the references zero the rest)
    mirrored, left = _mirror(x)
    # scipy's pocketfft, one batched call for the warm-start modes: about 2x numpy's loop.
    f_hat = scipy.fft.rfft(mirrored, workers=1)[:m_bins]
    del mirrored
    # The mirror is symmetric about sample left - 1/2, so every spectrum here is phase * (real
    # amplitude); the kernel works on the amplitudes (see _vmd_kernels).
    phase = _mirror_phase(m_bins, left, t_len)
    f = _amplitude(f_hat, phase)
    del f_hat

    if warm_start is not None:
        omega = np.array(warm_start.center_freqs, dtype=np.float64)
        if warm_start.modes is not None:
            modes_hat = scipy.fft.rfft(_mirror(warm_start.modes)[0], axis=-1, workers=1)
            u = _amplitude(modes_hat[:, :m_bins], phase)
            del modes_hat
        else:
            u = np.zeros((k_modes, m_bins))
    else:
        u = np.zeros((k_modes, m_bins))
        omega = _initial_omega(k_modes, init, n, seed)
    if dc:
        omega[0] = 0.0
    if fixed_point and (warm_start is None or warm_start.modes is None):
        fixed_point_modes(f, omega, alpha, 1.0 / t_len, u)
    # The accumulator enters the first sweep as the sum of modes 0..K-2 (see the kernel); for a
    # cold start that is exactly zero, like the references' scalar start.
    s = u[: k_modes - 1].sum(axis=0) if k_modes > 1 else np.zeros(m_bins)
    lam = np.zeros(m_bins)
    if relative_tol:
        # u_diff of a change by the whole signal: the scale of the relative test.
        tol = tol * float(np.dot(f, f)) / t_len
    g = f.copy()  # f_hat - lambda/2 with lambda = 0

    n_iter = 0
    if fixed_point and (warm_start is None or warm_start.modes is None):
        # The first sweep leaves modes at their fixed point unchanged (u_diff ~ eps) and only
        # then moves the centre frequencies: never stop on it.
        n_iter, u_diff = admm_sweeps(
            f, g, u, s, lam, omega, alpha, tau, dc, -1.0, 1, 1.0 / t_len,
        )  # fmt: skip
    if n_iter < max_iter:
        more, u_diff = admm_sweeps(
            f, g, u, s, lam, omega, alpha, tau, dc, tol, max_iter - n_iter, 1.0 / t_len,
        )  # fmt: skip
        n_iter += more
    del f, g, s, lam

    # One mode at a time back to the time domain: only one complex row is alive besides u and the
    # output (a batched irfft would hold all K spectra and their full-length inverses at once).
    modes = np.empty((k_modes, n))
    row = np.empty(m_bins + 1, dtype=np.complex128)
    for k in range(k_modes):
        np.multiply(u[k], phase, out=row[:m_bins])
        # The references set the -1/2 bin to conj(highest positive bin); irfft keeps its real
        # part, exactly what their real(ifft(...)) does with it.
        row[m_bins] = np.conj(row[m_bins - 1])
        modes[k] = scipy.fft.irfft(row, n=t_len, overwrite_x=True, workers=1)[left:left + n]
    del u, row, phase
    return VMDResult(
        modes=modes,
        center_freqs=omega,
        n_iter=int(n_iter),
        converged=bool(u_diff <= tol),
        u_diff=float(u_diff),
        backend='native',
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
        modes=modes,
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
