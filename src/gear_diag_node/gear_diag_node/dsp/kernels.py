"""The diagnosis' compiled kernels, one set (:class:`gear_msgs_py.compiled_kernels.KernelSet`).

Each attribute of :data:`KERNELS` is the kernel compiled ahead of time for this machine
(``gear-diag build-kernels``, run by ``make venv``), loaded without numba; where that module
is not built it is the numba function of the module named below (compiled once per machine
by numba's cache). Arrays are C-contiguous float32 (``f4``), float64 (``f8``) or int64
(``i8``); read-only arrays are accepted. Every kernel releases the GIL (``nogil=True``).
"""

from __future__ import annotations

from pathlib import Path

from gear_msgs_py.compiled_kernels import Export, KernelSet

__all__ = ['KERNELS']

_F1, _F2 = 'f8[::1]', 'f8[:, ::1]'
_S2 = 'f4[:, ::1]'

KERNELS = KernelSet('gear_diag', 'gear_diag_node.dsp', Path(__file__).parent, {
    # Fast Kurtogram: x_re, x_im, real, step, tap_w, tap_off, tap_n, tap_p, pad, demod_re,
    # demod_im, phase_re, phase_im, start, store, out_re, out_im, kurt
    'bank_kernel': Export(
        '_kurtogram_kernels:bank_kernel',
        f'void({_S2}, {_S2}, b1, i8, {_S2}, i8[:, ::1], i8[::1], i8[::1], i8, {_S2}, {_S2}, '
        f'{_S2}, {_S2}, i8, b1, {_S2}, {_S2}, {_F1})'),
    'real_kurtosis': Export('_kurtogram_kernels:real_kurtosis', f'f8({_F1})'),
    # VMD: f, g, u, s, lam, omega, alpha, tau, dc, tol, max_iter, inv_t (-> sweeps, u_diff)
    'admm_sweeps': Export(
        '_vmd_kernels:admm_sweeps',
        f'Tuple((i8, f8))({_F1}, {_F1}, {_F2}, {_F1}, {_F1}, {_F1}, f8, f8, b1, f8, i8, f8)'),
    # power, freq, omega, alpha, dc, tol, max_evals, max_step, hist_dx, hist_dr, n_hist
    'anderson_fixed_point': Export(
        '_vmd_kernels:anderson_fixed_point',
        f'Tuple((i8, b1, i8))({_F1}, {_F1}, {_F1}, f8, b1, f8, i8, f8, {_F2}, {_F2}, i8)'),
    # f, omega, alpha, inv_t, u
    'fixed_point_modes': Export(
        '_vmd_kernels:fixed_point_modes', f'void({_F1}, {_F1}, f8, f8, {_F2})'),
    # Mesh residual: y, w, cycles_per_sample, lower, upper / y, periodic, cycles_per_sample, out
    'phase_grid_spread': Export(
        '_residual_kernels:phase_grid_spread', f'void({_F1}, {_F1}, f8, {_F1}, {_F1})'),
    'phase_grid_read': Export(
        '_residual_kernels:phase_grid_read', f'void({_F1}, {_F1}, f8, {_F1})'),
    # Angle binning: values, angle_rev, first_rev, sums, count
    'bin_by_revolution': Export(
        '_tsa_kernels:bin_by_revolution',
        f'void({_F2}, {_F1}, i8, f8[:, :, ::1], i8[:, ::1])'),
}, depends=('kurtogram',))
