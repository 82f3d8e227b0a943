"""Compiled engine of the mesh stiffness: k_m lookups and the per-step values (numba).

The physics (potential-energy stiffness of each tooth pair, Eqs. 1-10) is computed once per
configuration in :mod:`.stiffness`, as one curve per pinion tooth sampled over its contact;
these kernels only read those curves at pinion angles given in pitches: which pairs are in
contact, on which side of an entry/exit jump a value lies (one rule, ``_EVENT_TOL``), and the
k_m over each integration step with the jumps inside it (:func:`step_values`, used by the
simulator's integrator). Compiled with ``cache=True``: once per machine, not per process.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ['evaluate_many', 'step_values']

#: Angle tolerance of the entry/exit instants, in pitches
#: (see :meth:`.stiffness.MeshStiffness.evaluate`).
_EVENT_TOL = 1e-9


@numba.njit(cache=True, inline='always')
def _pair_value(curves, tooth, local, span):  # pragma: no cover - compiled
    n = curves.shape[1]
    u = local / span
    if u < 0.0:
        u = 0.0
    elif u > 1.0:
        u = 1.0
    pos = u * (n - 1)
    i0 = min(int(pos), n - 2)
    w = pos - i0
    return curves[tooth, i0] * (1.0 - w) + curves[tooth, i0 + 1] * w


@numba.njit(cache=True, inline='always')
def _k_local(curves, span, pitch, n, local, edge):  # pragma: no cover - compiled
    # Pair of tooth n mod z at ``local`` plus, before ``edge``, the previous tooth's pair.
    z = curves.shape[0]
    # tooth = n mod z (n is a whole number) without an integer division.
    tooth = int(n - z * math.floor(n * (1.0 / z)))
    if tooth >= z:
        tooth -= z
    elif tooth < 0:
        tooth += z
    k = _pair_value(curves, tooth, local, span)
    if local < edge:
        k = k + _pair_value(curves, tooth - 1 if tooth > 0 else z - 1, local + pitch, span)
    return k


@numba.njit(cache=True, inline='always')
def _k_turns(curves, span, pitch, double_end, turns, after_event):  # pragma: no cover
    # k_m at the pinion angle ``turns`` (in pitches), on the side of an event given by
    # ``after_event`` when ``turns`` is within _EVENT_TOL of an entry/exit angle.
    if after_event:
        n = math.floor(turns + _EVENT_TOL)
        edge = double_end - _EVENT_TOL * pitch
    else:
        n = math.ceil(turns - _EVENT_TOL) - 1.0
        edge = double_end + _EVENT_TOL * pitch
    local = turns - n
    if local < 0.0:
        local = 0.0
    return _k_local(curves, span, pitch, n, local * pitch, edge)


@numba.njit(cache=True, inline='always')
def _k_at(curves, span, pitch, double_end, theta, after_event):  # pragma: no cover
    return _k_turns(curves, span, pitch, double_end, theta / pitch, after_event)


@numba.njit(cache=True)
def evaluate_many(curves, span, pitch, double_end, theta, after_event, out
                   ):  # pragma: no cover - compiled
    for i in range(theta.shape[0]):
        out[i] = _k_at(curves, span, pitch, double_end, theta[i], after_event)


@numba.njit(cache=True, inline='always')
def _slot(x, top, i_top):  # pragma: no cover - compiled
    # Sample index and weight of position x >= 0 (in curve samples), clamped to the curve.
    if x > top:
        x = top
    i0 = min(int(x), i_top)
    return i0, x - i0


@numba.njit(cache=True, error_model='numpy')
def step_values(curves, span, pitch, double_end, turns_b, levels, k_s, k_a, k_b, split,
                 event_pos, event_frac, event_turns):  # pragma: no cover - compiled
    # One pass over the steps; every angle is in pitches (turns_b), so that the entry and exit
    # tests below and the k_m lookups all read the same numbers (no division by the pitch
    # that could round a boundary to the other side of an event in one place and not in
    # another). The angle only advances (by less than a pitch per step), so the pitch count n
    # and tooth n mod z are carried from boundary to boundary, and the midpoint lies in the
    # pitch of one of its two boundaries. The common path (k just after each boundary, k at
    # each midpoint) reads the curves directly, in units of curve samples (the values of
    # _k_turns to rounding); the rare ones (k just before a jump, steps with a jump) call
    # _k_turns. No array is passed to an inlined helper there: numba would count references
    # to it at every call.
    #
    # One rule decides on which side of a jump every value lies, so that the result is a
    # continuous function of the angle (a steady state stays steady while rounding moves a
    # jump across a step boundary): k just after a boundary (k_s, the output's k) holds a
    # jump that lies less than _EVENT_TOL pitches after it; such a jump is reported at
    # fraction 0 exactly (the anti-alias filter then treats that sample as after the jump);
    # any other jump at fraction f of a step is applied by the integrator at the nearest
    # 2^-levels of the step, and each part of the step takes k at its own midpoint on its
    # own side of the jump, also when f rounds to 0 or 1.
    full = 1 << levels
    z = curves.shape[0]
    top = float(curves.shape[1] - 1)
    i_top = curves.shape[1] - 2
    scale = pitch * top / span  # curve samples per pitch
    d_end = double_end / pitch  # end of the double-contact zone after an entry, pitches
    edge = d_end - _EVENT_TOL
    edge_before = edge + 2.0 * _EVENT_TOL
    turns_a = turns_b[0]
    k_next = _k_turns(curves, span, pitch, double_end, turns_a, True)
    # Pitches passed since the last entry (at whole pitches) and exit (at d_end) angle.
    n_entry = math.floor(turns_a)
    n_exit = math.floor(turns_a - d_end)
    n_a = math.floor(turns_a + _EVENT_TOL)
    tooth_a = n_a % z
    for i in range(turns_b.shape[0] - 1):
        turns = turns_b[i + 1]
        # k_m jumps where a pair enters (local angle 0) or leaves (local = d_end).
        frac = -1.0
        ev = 0.0
        at_start = False
        nb = math.floor(turns)
        if nb > n_entry:
            ev = float(nb)
            frac = (ev - turns_a) / (turns - turns_a)
            at_start = n_a >= nb  # k just after the step start already has the new pair
        n_entry = nb
        nb = math.floor(turns - d_end)
        if nb > n_exit:
            ev = nb + d_end
            frac = (ev - turns_a) / (turns - turns_a)
            at_start = n_a == nb and turns_a - n_a >= edge  # ... has dropped the old one
        n_exit = nb
        if at_start:
            frac = 0.0
        elif frac > 1.0:
            frac = 1.0
        elif -1.0 < frac < 0.0:
            frac = 0.0
        dth = turns - turns_a
        ks = k_next
        k_s[i] = ks
        # k just after the step end: pair of tooth n mod z, plus the previous tooth's pair
        # before the end of the double-contact zone.
        n = math.floor(turns + _EVENT_TOL)
        tooth = tooth_a
        if n != n_a:
            tooth = (tooth_a + (n - n_a)) % z
        local = turns - n
        if local < 0.0:
            local = 0.0
        j, w = _slot(local * scale, top, i_top)
        k = curves[tooth, j] * (1.0 - w) + curves[tooth, j + 1] * w
        if local < edge:
            prev = tooth - 1 if tooth > 0 else z - 1
            j, w = _slot(local * scale + scale, top, i_top)
            k += curves[prev, j] * (1.0 - w) + curves[prev, j + 1] * w
        k_next = k
        m = -1
        if frac >= 0.0:
            m = int(np.rint(frac * full))
        event_pos[i] = m
        event_frac[i] = frac
        event_turns[i] = ev
        if m >= 0:
            # A step with a jump: the part before it takes k at its midpoint before the jump,
            # the part after at its midpoint after the jump; a jump rounded to the start or
            # the end of the step leaves one part, which covers the whole step.
            split[i] = m if 0 < m < full else 0
            fa = m / full
            if m > 0:
                k_a[i] = _k_turns(curves, span, pitch, double_end, turns_a + 0.5 * fa * dth,
                                  False)
            if m < full:
                k_b[i] = _k_turns(curves, span, pitch, double_end,
                                  turns_a + 0.5 * (1.0 + fa) * dth, True)
            if m == 0:
                k_a[i] = k_b[i]
            elif m == full:
                k_b[i] = k_a[i]
        else:
            # No jump inside: Simpson average of k over the step. Just before the step end k
            # is the value after it unless the end lies within _EVENT_TOL before a jump.
            k_end = k
            if math.ceil(turns - _EVENT_TOL) - 1 != n or edge <= local < edge_before:
                k_end = _k_turns(curves, span, pitch, double_end, turns, False)
            split[i] = 0
            mid = 0.5 * (turns_a + turns)
            n_mid = math.floor(mid + _EVENT_TOL)
            t_mid = tooth if n_mid == n else tooth_a
            local = mid - n_mid
            if local < 0.0:
                local = 0.0
            j, w = _slot(local * scale, top, i_top)
            k_mid = curves[t_mid, j] * (1.0 - w) + curves[t_mid, j + 1] * w
            if local < edge:
                prev = t_mid - 1 if t_mid > 0 else z - 1
                j, w = _slot(local * scale + scale, top, i_top)
                k_mid += curves[prev, j] * (1.0 - w) + curves[prev, j + 1] * w
            k = (ks + 4.0 * k_mid + k_end) / 6.0
            k_a[i] = k
            k_b[i] = k
        turns_a = turns
        n_a = n
        tooth_a = tooth
