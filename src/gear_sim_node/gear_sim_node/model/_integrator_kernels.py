"""Compiled kernel of the integrator (numba): a run of fixed steps of the gear model.

The kernel knows nothing about gears: it advances s_{n+1} = Phi(k) s_n + G0(k) e_n + G1(k)
e_{n+1} + g_F(k) F_0,n with the tables of :mod:`.dynamics`, splits a step at the sub-step
``split[n] / 2^J`` where k jumps (k_a before, k_b after), and evaluates the pinion
acceleration along the line of action at every step start. Called through
:data:`gear_sim_node.model.kernels.KERNELS` (compiled ahead of time where built, else by
numba with ``cache=True``); :func:`gear_sim_node.model.integrator.integrate` is its Python
interface.
"""

from __future__ import annotations

import numba

from gear_sim_node.model.dynamics import N_PACKED, N_STATES

__all__ = ['advance_steps']

_NS = N_STATES
_ND = N_PACKED


def _apply_source() -> str:
    """Source of ``_apply``: the 9 x 6 multiply-add of one step written out.

    s <- Phi(k) s + G0(k) e0 + G1(k) e1 + g_F(k) f0 with the maps interpolated linearly in k
    between grid points i and i + 1 as M_i + w (M_{i+1} - M_i) (:attr:`DiscreteTables.packed`).
    Straight-line code keeps the 6 accumulators in registers (a loop over a scratch array
    would store and reload them: numba cannot tell the scratch array from the tables), and
    LLVM's SLP vectoriser (enabled for this kernel set, ``slp_vectorize``) packs the rows
    into vector fused multiply-adds. The sum runs in two chains, the inputs (e0, e1, f0,
    known before the step) and the displacements in one, the velocities in the other, added
    at the end: the state of one step waits for the previous one, so the chain length is what
    a step costs. Reassociation and fused multiply-adds change the result only at the rounding
    level (relative 1e-14 over a run); nothing assumes finite values, so a divergence stays
    visible.
    """
    inputs = [f's[{c}]' for c in range(_NS)] + ['e0', 'e1', 'f0']
    lines = ['def _apply(mat, k0, dk, level, k, s, e0, e1, f0):',
             '    nk = mat.shape[1]',
             '    x = (k - k0) / dk',
             '    i = int(x)',
             '    if i < 0:',
             '        i = 0',
             '    elif i > nk - 2:',
             '        i = nk - 2',
             '    w = x - i',
             '    t = mat[level, i]']
    lines += [f'    u{c} = {u}' for c, u in enumerate(inputs)]
    half = _NS // 2
    chains = (('a', [_NS, _NS + 1, _NS + 2, *range(half)]), ('b', list(range(half, _NS))))
    for name, columns in chains:
        for j, c in enumerate(columns):
            op = '=' if j == 0 else '+='
            lines += [f'    {name}{r} {op} (t[{c}, {r}] + w * t[{_ND + c}, {r}]) * u{c}'
                      for r in range(_NS)]
    lines += [f'    s[{r}] = a{r} + b{r}' for r in range(_NS)]
    return '\n'.join(lines) + '\n'


_namespace: dict = {}
exec(compile(_apply_source(), '<gear_sim_node.model._integrator_kernels._apply>', 'exec'),  # noqa: S102
     _namespace)
# Inlined into advance_steps (numba IR inlining): never compiled or cached on its own.
_apply = numba.njit(fastmath={'contract', 'reassoc'}, inline='always')(_namespace['_apply'])


@numba.njit(cache=True, fastmath={'contract', 'reassoc'})
def advance_steps(mat, k0, dk, levels, state, k_a, k_b, split, e, f0,
            k_s, c_s, de_s, coef, ev_pos, ev_state, out):  # pragma: no cover
    n_steps = k_a.shape[0]
    full = 1 << levels
    kb, cb, mp = coef[0], coef[1], coef[2]
    row = 0  # row of ev_state for the next recorded event
    for n in range(n_steps):
        # Pinion acceleration along the line of action at t_n (Eq. 11, first two rows):
        # state = [u_p, u_g, q, u_p', u_g', q'] (dynamics), delta = u_p - u_g + q - e.
        d = state[0] - state[1] + state[2] - e[n]
        dd = state[3] - state[4] + state[5] - de_s[n]
        force = k_s[n] * d + c_s[n] * dd
        out[n] = (-kb * state[0] - cb * state[3] - force) / mp
        m = split[n]
        rec = ev_pos[n]
        if rec == 0:
            ev_state[row, :] = state
        if m <= 0:
            _apply(mat, k0, dk, 0, k_a[n], state, e[n], e[n + 1], f0[n])
            if rec == full:
                ev_state[row, :] = state
        else:
            de = e[n + 1] - e[n]
            pos = 0
            for part in range(2):
                count = m if part == 0 else full - m
                k = k_a[n] if part == 0 else k_b[n]
                for j in range(1, levels + 1):
                    if (count >> (levels - j)) & 1:
                        nxt = pos + (1 << (levels - j))
                        ea = e[n] + de * pos / full
                        eb = e[n] + de * nxt / full
                        _apply(mat, k0, dk, j, k, state, ea, eb, f0[n])
                        pos = nxt
                if part == 0 and rec == m:
                    ev_state[row, :] = state
        if rec >= 0:
            row += 1
