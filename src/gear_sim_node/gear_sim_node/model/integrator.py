"""Fixed-step exact-discretisation integrator of the linear time-varying gear model.

The kernel knows nothing about gears: it advances s_{n+1} = Phi(k) s_n + G0(k) e_n + G1(k)
e_{n+1} + g_F(k) F_0,n with the tables of :mod:`.dynamics`, splits a step at the sub-step
``split[n] / 2^J`` where k jumps (k_a before, k_b after), and evaluates the pinion
acceleration along the line of action at every step start. Stiffness, excitations and
outputs are computed by the parts around it (:mod:`.simulator`). Compiled with numba
(``cache=True``: compiled once per machine, not per call).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import numba
import numba.core.config
import numpy as np

from gear_sim_node.model.dynamics import N_PACKED, N_STATES, SPLIT_LEVELS, DiscreteTables

__all__ = ['OutputCoefficients', 'integrate']


_NS = N_STATES
_ND = N_PACKED


def _apply_source() -> str:
    """Source of ``_apply``: the 9 x 6 multiply-add of one step written out.

    s <- Phi(k) s + G0(k) e0 + G1(k) e1 + g_F(k) f0 with the maps interpolated linearly in k
    between grid points i and i + 1 as M_i + w (M_{i+1} - M_i) (:attr:`DiscreteTables.packed`).
    Straight-line code keeps the 6 accumulators in registers (a loop over a scratch array
    would store and reload them: numba cannot tell the scratch array from the tables), and
    LLVM's SLP vectoriser (enabled for this kernel, :func:`_slp_vectorize`) packs the rows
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
exec(compile(_apply_source(), '<gear_sim_node.model.integrator._apply>', 'exec'), _namespace)  # noqa: S102
# Inlined into _kernel (numba IR inlining), so it is never compiled or cached on its own.
_apply = numba.njit(fastmath={'contract', 'reassoc'}, inline='always')(_namespace['_apply'])


@contextlib.contextmanager
def _slp_vectorize() -> Iterator[None]:
    """Compile with LLVM's SLP vectoriser (``NUMBA_SLP_VECTORIZE``, off by default in numba).

    It only packs independent scalar operations into vector ones and keeps IEEE semantics;
    numba reads the setting whenever it optimises a newly compiled function, so it applies to
    the kernel compiled (or loaded from the cache) inside this block.
    """
    old = numba.core.config.SLP_VECTORIZE
    numba.core.config.SLP_VECTORIZE = 1
    try:
        yield
    finally:
        numba.core.config.SLP_VECTORIZE = old


@numba.njit(cache=True, fastmath={'contract', 'reassoc'})
def _kernel(mat, k0, dk, levels, state, k_a, k_b, split, e, f0,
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


class OutputCoefficients:
    """Constants of the output equation: pinion bearing stiffness, damping and mass.

    In N/m, N s/m and kg.
    """

    def __init__(self, k_bearing: float, c_bearing: float, mass_kg: float) -> None:
        self.array = np.array([k_bearing, c_bearing, mass_kg])


def integrate(tables: DiscreteTables, state: np.ndarray, *, k_a: np.ndarray, k_b: np.ndarray,
              split: np.ndarray, e: np.ndarray, f0: np.ndarray, k_s: np.ndarray,
              c_s: np.ndarray, de_s: np.ndarray, coef: OutputCoefficients,
              event_pos: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Advance ``state`` (in place) over ``len(k_a)`` steps; return a_LOA at each step start.

    Parameters
    ----------
    tables : DiscreteTables
        One-step maps for the step of this run.
    state : numpy.ndarray
        (6,) state [u_p, u_g, q, and their velocities] along the line of action
        (:mod:`.dynamics`), m and m/s; updated.
    k_a, k_b : numpy.ndarray
        Mesh stiffness over each step (k_a before, k_b after the split), N/m.
    split : numpy.ndarray
        int64: 0 for no split, else the split point in units of step / 2^SPLIT_LEVELS.
    e : numpy.ndarray
        Mesh displacement excitation at the N + 1 step boundaries, m.
    f0 : numpy.ndarray
        Torque-equivalent mesh force F_0 over each step, N.
    k_s, c_s, de_s : numpy.ndarray
        Mesh stiffness, damping and excitation rate at each step start (for the output).
    coef : OutputCoefficients
        Output constants.
    event_pos : numpy.ndarray, optional
        int64 per step: -1, or the position (0 .. 2^SPLIT_LEVELS, in step / 2^SPLIT_LEVELS)
        of a stiffness jump inside that step, where the state is to be recorded.

    Returns
    -------
    out : numpy.ndarray
        a_LOA at each step start, m/s^2.
    event_states : numpy.ndarray
        (number of events, 6) state at each recorded event, in step order.
    """
    n = len(k_a)
    out = np.empty(n)
    if event_pos is None:
        event_pos = np.full(n, -1, dtype=np.int64)
    ev_pos = np.ascontiguousarray(event_pos, dtype=np.int64)
    ev_state = np.zeros((int(np.count_nonzero(ev_pos >= 0)), state.shape[0]))
    if n == 0:
        return out, ev_state
    if len(e) != n + 1:
        msg = f'len(e)={len(e)} must be len(k_a) + 1 = {n + 1}'
        raise ValueError(msg)
    if state.shape != (N_STATES,) or not state.flags.c_contiguous:
        msg = f'state must be a contiguous ({N_STATES},) array, got shape {state.shape}'
        raise ValueError(msg)
    with _slp_vectorize():
        _run_kernel(tables, state, k_a, k_b, split, e, f0, k_s, c_s, de_s, coef, ev_pos, ev_state,
                    out)
    return out, ev_state


def _run_kernel(tables, state, k_a, k_b, split, e, f0, k_s, c_s, de_s, coef, ev_pos, ev_state,
                out) -> None:
    _kernel(tables.packed, tables.k0, tables.dk, SPLIT_LEVELS,
            state, np.ascontiguousarray(k_a, dtype=np.float64),
            np.ascontiguousarray(k_b, dtype=np.float64),
            np.ascontiguousarray(split, dtype=np.int64), np.ascontiguousarray(e, np.float64),
            np.ascontiguousarray(f0, np.float64), np.ascontiguousarray(k_s, np.float64),
            np.ascontiguousarray(c_s, np.float64), np.ascontiguousarray(de_s, np.float64),
            coef.array, ev_pos, ev_state, out)
