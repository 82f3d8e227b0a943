"""Fixed-step exact-discretisation integrator of the linear time-varying gear model.

The kernel knows nothing about gears: it advances s_{n+1} = Phi(k) s_n + G0(k) e_n + G1(k)
e_{n+1} + g_F(k) F_0,n with the tables of :mod:`.dynamics`, splits a step at the sub-step
``split[n] / 2^J`` where k jumps (k_a before, k_b after), and evaluates the pinion
acceleration along the line of action at every step start. Stiffness, excitations and
outputs are computed by the parts around it (:mod:`.simulator`). The kernel itself is
:func:`~gear_sim_node.model._integrator_kernels.advance_steps`, compiled ahead of time where
built (:mod:`gear_sim_node.model.kernels`), else by numba (once per machine).
"""

from __future__ import annotations

import numpy as np

from gear_sim_node.model.dynamics import N_STATES, SPLIT_LEVELS, DiscreteTables
from gear_sim_node.model.kernels import KERNELS

__all__ = ['OutputCoefficients', 'integrate']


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
    _run_kernel(tables, state, k_a, k_b, split, e, f0, k_s, c_s, de_s, coef, ev_pos, ev_state,
                out)
    return out, ev_state


def _run_kernel(tables, state, k_a, k_b, split, e, f0, k_s, c_s, de_s, coef, ev_pos, ev_state,
                out) -> None:
    KERNELS.advance_steps(tables.packed, tables.k0, tables.dk, SPLIT_LEVELS,
                          state, np.ascontiguousarray(k_a, dtype=np.float64),
                          np.ascontiguousarray(k_b, dtype=np.float64),
                          np.ascontiguousarray(split, dtype=np.int64),
                          np.ascontiguousarray(e, np.float64),
                          np.ascontiguousarray(f0, np.float64),
                          np.ascontiguousarray(k_s, np.float64),
                          np.ascontiguousarray(c_s, np.float64),
                          np.ascontiguousarray(de_s, np.float64), coef.array, ev_pos, ev_state,
                          out)
