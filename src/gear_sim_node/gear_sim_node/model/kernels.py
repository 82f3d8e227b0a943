"""The simulator's compiled kernels, one set (:class:`gear_msgs_py.compiled_kernels.KernelSet`).

Each attribute of :data:`KERNELS` is the kernel compiled ahead of time for this machine
(``gear-sim build-kernels``, run by ``make venv``), loaded without numba; where that module
is not built it is the numba function of the module named below (compiled once per machine
by numba's cache). Arrays are C-contiguous float64 (``f8``) or int64 (``i8``); read-only
arrays are accepted.
"""

from __future__ import annotations

from pathlib import Path

from gear_msgs_py.compiled_kernels import Export, KernelSet

__all__ = ['KERNELS']

_F1, _F2, _F3, _F4 = 'f8[::1]', 'f8[:, ::1]', 'f8[:, :, ::1]', 'f8[:, :, :, ::1]'
_I1 = 'i8[::1]'

KERNELS = KernelSet('gear_sim', 'gear_sim_node.model', Path(__file__).parent, {
    # mat, k0, dk, levels, state, k_a, k_b, split, e, f0, k_s, c_s, de_s, coef, ev_pos,
    # ev_state, out
    'advance_steps': Export(
        '_integrator_kernels:advance_steps',
        f'void({_F4}, f8, f8, i8, {_F1}, {_F1}, {_F1}, {_I1}, {_F1}, {_F1}, {_F1}, {_F1}, '
        f'{_F1}, {_F1}, {_I1}, {_F2}, {_F1})'),
    # curves, span, pitch, double_end, theta, after_event, out
    'evaluate_many': Export(
        '_stiffness_kernels:evaluate_many', f'void({_F2}, f8, f8, f8, {_F1}, b1, {_F1})'),
    # curves, span, pitch, double_end, turns_b, levels, k_s, k_a, k_b, split, event_pos,
    # event_frac, event_turns
    'step_values': Export(
        '_stiffness_kernels:step_values',
        f'void({_F2}, f8, f8, f8, {_F1}, i8, {_F1}, {_F1}, {_F1}, {_I1}, {_I1}, {_F1}, '
        f'{_F1})'),
    # theta, omega, order, phase, amp, e, de
    'harmonic_recurrence': Export(
        '_excitation_kernels:harmonic_recurrence',
        f'void({_F1}, {_F1}, f8, f8, f8, {_F1}, {_F1})'),
    # corr, tau, xs, f_pp, y_pp, half_width, q
    'add_jump_residuals': Export(
        '_antialias_kernels:add_jump_residuals',
        f'void({_F1}, {_F1}, {_F2}, {_F3}, {_F3}, i8, i8)'),
    # table, phases, pad, pitches, turns0, per_sample, out
    'orbit_samples': Export('_orbit_kernels:orbit_samples',
                            f'void({_F1}, i8, i8, i8, f8, f8, {_F1})'),
}, slp_vectorize=True, depends=('dynamics',))
