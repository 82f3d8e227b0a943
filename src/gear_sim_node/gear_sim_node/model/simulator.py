"""Streaming simulator and one-shot :func:`simulate` of the spalled gear pair.

Composition (each part swappable without touching the integrator):

* :class:`~.stiffness.MeshStiffness` - k_m(theta) from the potential-energy method, with the
  entry/exit angles where it jumps (:meth:`~.stiffness.MeshStiffness.step_values`: k over
  each step and the jumps inside it, compiled);
* speed schedule - nominal pinion speed with smooth ramps on changes, plus the optional
  once-per-turn ripple; gives theta at every step boundary;
* :mod:`.excitation` parts - displacement excitations e(theta, omega) along the line of action;
* :class:`~.dynamics.LinearGearModel` + :class:`~.dynamics.DiscreteTables` - the linear system
  and its exact one-step maps;
* :func:`~.integrator.integrate` - the numba kernel (it also records the state at every
  stiffness jump);
* :mod:`.antialias` - the acquisition's anti-alias filter, applied exactly to the jumps of
  a(t) (all orders) at those instants, ``half_width`` samples ahead;
* :mod:`.output` stages - transfer path and sensor noise;
* :mod:`.periodic_orbit` - at a constant operating point, the settled revolution tabulated
  once from runs of this integrator and read at every later sample's angle (the integrator
  takes over again at the next change).
"""

from __future__ import annotations

import dataclasses
import math
import operator
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import Any

import numpy as np

from gear_sim_node.model.antialias import (
    BandLimitedStream,
    JumpTables,
    anti_alias_kernel,
    jump_tables,
)
from gear_sim_node.model.dynamics import (
    N_STATES,
    SPLIT_LEVELS,
    DiscreteTables,
    LinearGearModel,
    build_tables,
)
from gear_sim_node.model.errors import ModelConfigError, ModelError
from gear_sim_node.model.excitation import excitations_for
from gear_sim_node.model.integrator import OutputCoefficients, integrate
from gear_sim_node.model.output import output_stages_for
from gear_sim_node.model.params import GearPairParams, SimConfig, SpallGeometry, parse_teeth
from gear_sim_node.model.periodic_orbit import (
    MAX_REVOLUTION_SAMPLES,
    PeriodicOrbit,
    tabulate_orbit,
)
from gear_sim_node.model.stiffness import MeshStiffness, build_mesh_stiffness

__all__ = ['ORBIT_SETTLE_S', 'RAMP_S', 'SimulationResult', 'Simulator', 'simulate']

#: Duration of the raised-cosine ramp applied when rpm or torque change at run time, s.
RAMP_S = 0.2
#: Time after a change (start, end of a ramp, a new spall) before the periodic steady state
#: takes over, and the settling of each run that tabulates it, s (at least ``settle_s``).
#: The start transient from rest is below 1e-8 of the output after 10 ms, at round-off
#: after 20 ms (Table 1 pair, 900-4500 rpm).
ORBIT_SETTLE_S = 0.02
#: Fields :meth:`Simulator.update` accepts.
UPDATABLE = frozenset({'rpm', 'input_torque_nm', 'load_torque_nm', 'spalled_teeth', 'spall',
                       'noise_std_ms2'})


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Output of :func:`simulate`.

    Attributes
    ----------
    a_py : numpy.ndarray
        Pinion acceleration along the line of action, m/s^2 (float64).
    fs_hz : float
        Sample rate, Hz.
    config : SimConfig
        The configuration simulated.

    The sample times, pinion angles and k_m (:attr:`time_s`, :attr:`pinion_angle_rad`,
    :attr:`mesh_stiffness_n_per_m`) are computed on first use from ``config`` (the
    operating point of :func:`simulate` is constant): a record written to a file needs none.
    """

    a_py: np.ndarray
    fs_hz: float
    config: SimConfig

    @cached_property
    def time_s(self) -> np.ndarray:
        """Sample times from the first output sample, s."""
        t = np.arange(self.a_py.shape[0], dtype=float)
        t /= self.fs_hz
        return t

    @cached_property
    def pinion_angle_rad(self) -> np.ndarray:
        """Pinion angle at each sample, rad in [0, 2 pi) (tooth j enters contact at j 2 pi / z_p).

        The nominal angle ``initial_angle_rad + omega t``, plus the once-per-turn ripple of
        ``extensions.speed_fluctuation`` (a) where set: theta + a sin theta, as simulated.
        """
        cfg = self.config
        theta = np.arange(self.a_py.shape[0], dtype=float)
        theta *= cfg.rpm * math.pi / 30.0 / self.fs_hz
        theta += cfg.initial_angle_rad
        np.mod(theta, 2.0 * math.pi, out=theta)
        ripple = cfg.extensions.speed_fluctuation
        if ripple > 0.0:
            theta += ripple * np.sin(theta)
            np.mod(theta, 2.0 * math.pi, out=theta)
        return theta

    @cached_property
    def mesh_stiffness_n_per_m(self) -> np.ndarray:
        """k_m at each sample, N/m."""
        cfg = self.config
        stiffness = build_mesh_stiffness(cfg.pair, cfg.spalled_teeth, cfg.spall)
        return stiffness.evaluate(self.pinion_angle_rad)


class _Ramp:
    """A quantity that moves from ``start`` to ``target`` along a raised cosine."""

    def __init__(self, value: float) -> None:
        self.start = value
        self.target = value
        self.t0 = 0.0
        self.length = 0.0

    def set(self, target: float, t_now: float, length: float) -> None:
        current = float(self.at(np.array([t_now]))[0])
        self.start, self.target, self.t0, self.length = current, float(target), t_now, length

    @property
    def constant(self) -> bool:
        """True when the value is ``target`` at all times (no ramp in progress or ahead)."""
        return self.length <= 0.0 or self.start == self.target

    def end(self) -> float:
        """Time from which the value is ``target`` (the start of time when constant), s."""
        return -math.inf if self.constant else self.t0 + self.length

    def at(self, t: np.ndarray) -> np.ndarray:
        if self.length <= 0.0 or self.start == self.target:
            return np.full(t.shape, self.target)
        u = np.clip((t - self.t0) / self.length, 0.0, 1.0)
        return self.start + (self.target - self.start) * 0.5 * (1.0 - np.cos(math.pi * u))


class Simulator:
    """Sample-by-sample simulation of a running gear pair that keeps its state across chunks.

    Parameters
    ----------
    config : SimConfig
        Initial configuration (``duration_s`` is ignored; :meth:`step` decides).
    periodic_steady_state : bool
        Read the output from the tabulated periodic steady state (:mod:`.periodic_orbit`)
        while speed, torques and spalls stay constant (:data:`ORBIT_SETTLE_S` after a change;
        with the anti-alias filter on and a revolution of at most 2^17 samples); False
        integrates every sample.

    Examples
    --------
    >>> sim = Simulator(SimConfig(rpm=1500.0, spalled_teeth=(0, 2)))
    >>> chunk = sim.step(4096)
    >>> sim.update(rpm=3000.0)  # ramps over RAMP_S, no restart
    """

    def __init__(self, config: SimConfig, *, periodic_steady_state: bool = True) -> None:
        self._config = config
        self._periodic = bool(periodic_steady_state) and config.anti_alias
        self._orbit: PeriodicOrbit | None = None
        self._substeps = config.substeps
        self._fs = config.fs_hz
        self._h = 1.0 / (config.fs_hz * config.substeps)
        self._model = LinearGearModel.from_params(config.pair)
        self._stiffness = build_mesh_stiffness(config.pair, config.spalled_teeth, config.spall)
        self._pending: MeshStiffness | None = None
        self._tables = self._tables_for(self._stiffness)
        self._excitations = excitations_for(config)
        self._stages = output_stages_for(config)
        bearing = config.pair.pinion.bearing
        self._coef = OutputCoefficients(bearing.stiffness_n_per_m, bearing.damping_ns_per_m,
                                        config.pair.pinion.mass_kg)
        self._rpm = _Ramp(config.rpm)
        self._t_in = _Ramp(config.input_torque_nm)
        self._t_out = _Ramp(config.load_torque_nm)
        self._check_step_angle(config.rpm)
        # Internal time runs from -settle_s; output sample 0 is at t = 0.
        n_settle = int(round(config.settle_s * config.fs_hz))
        self._t_internal_index = -n_settle * self._substeps
        # The running pinion angle is kept in pitches, wrapped by whole revolutions (an exact
        # subtraction of a multiple of z_p), and advanced at constant speed by a per-step
        # increment times the step count (no running sum): at a speed with a whole number of
        # pitches per 2^k samples (1500 rpm: 25/4096 pitch per sample at 65,536 Hz) every
        # angle is exact and the steady state repeats bit for bit, at any chunking.
        self._pitch = self._stiffness.pitch_angle_rad
        self._teeth = config.pair.pinion.teeth
        self._turns = self._wrap(config.initial_angle_rad / self._pitch
                                 - self._turns_per_step(config.rpm) * n_settle * self._substeps)
        self._state = self._rest_state()
        self._index = 0
        cutoff = config.anti_alias_cutoff_hz
        kernel = anti_alias_kernel(float(cutoff), float(config.fs_hz)) if cutoff > 0 else None
        self._band = BandLimitedStream(kernel, channels=2)
        # The settling run goes through the filter too (jumps just before sample 0 shape the
        # first samples); the filter's look-ahead is simulated once here and kept.
        self._produce(n_settle, discard=True)
        # Internal step index from which the periodic steady state may take over.
        self._steady_from = -n_settle * self._substeps + self._orbit_settle_steps()

    # -- properties ------------------------------------------------------------------------
    @property
    def config(self) -> SimConfig:
        """The configuration with the latest :meth:`update` applied (targets of ramps)."""
        return self._config

    @property
    def sample_index(self) -> int:
        """Index of the next output sample (0 for the first)."""
        return self._index

    @property
    def pinion_angle_rad(self) -> float:
        """Nominal pinion angle at the next sample (wrapped to one revolution)."""
        if self._band.buffered:
            return math.fmod(self._band.side(0), 2.0 * math.pi)
        return self._turns * self._pitch

    @property
    def current_rpm(self) -> float:
        """Pinion speed at the next sample, rev/min (follows ramps)."""
        t_out = self._t_now() - self._band.buffered * self._substeps * self._h
        return float(self._rpm.at(np.array([t_out]))[0])

    @property
    def lookahead_samples(self) -> int:
        """Samples simulated ahead of the output for the anti-alias filter (0 when off).

        Run-time changes (:meth:`update`) start at the first sample not yet simulated, i.e.
        this many samples after the next returned one (0.49 ms at 65,536 Hz); also when the
        output comes from the periodic steady state (the integrator resumes that far ahead).
        """
        return self._band.lookahead

    @property
    def periodic_steady_state(self) -> bool:
        """True while the output is read from the tabulated periodic steady state."""
        return self._orbit is not None

    @property
    def mesh_stiffness(self) -> MeshStiffness:
        """The k_m(theta) in use."""
        return self._stiffness

    # -- public API ------------------------------------------------------------------------
    def step(self, n_samples: int) -> np.ndarray:
        """Simulate the next ``n_samples`` output samples; return a_py in m/s^2 (float64)."""
        return self._step(n_samples, with_state=False)[0]

    def step_with_state(self, n_samples: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Like :meth:`step`, with the pinion angle (rad) and k_m (N/m) at every sample.

        Raises
        ------
        ModelConfigError
            If ``n_samples`` is not an integer >= 0.
        """
        return self._step(n_samples, with_state=True)

    def _step(self, n_samples: int, *, with_state: bool
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        try:
            n = operator.index(n_samples)
        except TypeError:
            n = -1
        if n < 0 or isinstance(n_samples, bool):
            msg = f'n_samples={n_samples!r} must be an integer >= 0'
            raise ModelConfigError(msg)
        if self._orbit is None and self._orbit_due():
            self._enter_orbit()
        if self._orbit is not None:
            a, angle, k = self._produce_from_orbit(n, with_state=with_state)
        else:
            a, angle, k = self._produce(n)
        for stage in self._stages:
            a = stage.process(a)
        self._index += n
        return a, angle, k

    def update(self, **changes: Any) -> None:
        """Change operating point or fault at run time, without restarting.

        rpm and torques ramp to the new values over :data:`RAMP_S` (raised cosine); a new
        set of spalled teeth or spall geometry takes effect at the first step where the old and
        new stiffness agree (no tooth whose curve changes is at its pits), so k_m never jumps
        except at real contact changes; noise level changes at once.
        """
        unknown = set(changes) - UPDATABLE
        if unknown:
            msg = f'cannot update {sorted(unknown)} at run time (updatable: {sorted(UPDATABLE)})'
            raise ModelConfigError(msg)
        new = self._config.replace(**changes)
        if self._orbit is not None and set(changes) - {'noise_std_ms2'}:
            self._leave_orbit()
        t_now = self._t_now()
        if 'rpm' in changes and new.rpm != self._rpm.target:
            self._check_step_angle(new.rpm)
            self._rpm.set(new.rpm, t_now, RAMP_S)
        if 'input_torque_nm' in changes:
            self._t_in.set(new.input_torque_nm, t_now, RAMP_S)
        if 'load_torque_nm' in changes:
            self._t_out.set(new.load_torque_nm, t_now, RAMP_S)
        if 'spalled_teeth' in changes or 'spall' in changes:
            teeth = parse_teeth(new.spalled_teeth, teeth=new.pair.pinion.teeth)
            spall = new.spall if isinstance(new.spall, SpallGeometry) else self._config.spall
            stiff = build_mesh_stiffness(new.pair, teeth, spall)
            tables = self._tables_for(stiff)
            if tables is not self._tables:
                self._tables = tables
            self._pending = stiff
        if 'noise_std_ms2' in changes:
            for stage in self._stages:
                if hasattr(stage, 'std_ms2'):
                    stage.std_ms2 = new.noise_std_ms2  # type: ignore[attr-defined]
        self._config = new
        ramps_end = max(r.end() for r in (self._rpm, self._t_in, self._t_out))
        if ramps_end > -math.inf:
            self._steady_from = max(self._steady_from, math.ceil(ramps_end / self._h)
                                    + self._orbit_settle_steps())

    # -- periodic steady state -------------------------------------------------------------
    def _orbit_settle_steps(self) -> int:
        settle = max(self._config.settle_s, ORBIT_SETTLE_S)
        return int(round(settle * self._fs)) * self._substeps

    def _revolution_samples(self) -> float:
        """One pinion revolution at the target speed, output samples."""
        return self._teeth / self._samples_turns()

    def _orbit_due(self) -> bool:
        """Whether the periodic steady state may take over at the next sample.

        ``_steady_from`` lies ``ORBIT_SETTLE_S`` past the end of every ramp and spall switch
        (:meth:`update` and :meth:`_produce` move it on), so no ramp is in progress after it.
        """
        if not self._periodic or self._pending is not None:
            return False
        if self._t_internal_index < self._steady_from:
            return False
        return self._revolution_samples() <= MAX_REVOLUTION_SAMPLES

    def _orbit_for_config(self) -> PeriodicOrbit:
        cfg = self._config
        # Only what shapes the raw output is part of the key (the output stages come after).
        key = cfg.replace(duration_s=1.0, noise_std_ms2=0.0, seed=None, initial_angle_rad=0.0,
                          extensions=dataclasses.replace(cfg.extensions, transfer_path_hz=0.0,
                                                         transfer_path_damping=0.05))
        return _orbit_cached(key)

    def _enter_orbit(self) -> None:
        """Read the output from the periodic steady state from the next sample on."""
        self._orbit = self._orbit_for_config()
        # The look-ahead the integrator has simulated is dropped, so that every sample of a
        # steady run comes from the orbit (a fresh start's too): the running angle and time
        # go back to the next sample's.
        buffered = self._band.buffered
        self._turns = self._wrap(self._turns - buffered * self._samples_turns())
        self._t_internal_index -= buffered * self._substeps
        self._band = BandLimitedStream(self._band.kernel, channels=2)

    def _add_ripple(self, turns: np.ndarray) -> float:
        """Add the once-per-turn speed ripple a to nominal angles ``turns`` (pitches), in place.

        omega = omega_nom (1 + a cos theta)  ->  theta + a sin theta to first order. Returns
        a (0 when the extension is off, ``turns`` unchanged).
        """
        ripple = self._config.extensions.speed_fluctuation
        if ripple > 0.0:
            turns += ripple * np.sin(turns * self._pitch) / self._pitch
        return ripple

    def _samples_turns(self) -> float:
        """Pitches turned per output sample at the target speed."""
        return self._turns_per_step(self._rpm.target) * self._substeps

    def _produce_from_orbit(self, n: int, *, with_state: bool
                            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Next ``n`` samples from the orbit (with their angle and k_m if ``with_state``)."""
        assert self._orbit is not None
        per_sample = self._samples_turns()
        a = self._orbit.samples(self._turns, per_sample, n)
        theta = k = a
        if with_state:
            turns = np.arange(n, dtype=float)
            turns *= per_sample
            turns += self._turns
            self._add_ripple(turns)
            theta = turns * self._pitch
            k = self._stiffness.evaluate(theta)
        self._turns = self._wrap(self._turns + n * per_sample)
        self._t_internal_index += n * self._substeps
        return a, theta, k

    def _leave_orbit(self) -> None:
        """Hand the output back to the integrator at the next sample not yet returned."""
        self._orbit = None
        self._settle_into(self._turns)

    def _settle_into(self, turns: float, n: int = 0) -> np.ndarray:
        """Start from rest and settle so that the next sample is at nominal angle ``turns``.

        In pitches. As a fresh start does before its first sample: from the static
        equilibrium ``ORBIT_SETTLE_S`` (or ``settle_s``) earlier, through the anti-alias
        filter, whose look-ahead is simulated again. The internal time goes back as far.
        Returns the next ``n`` raw samples (before the output stages), integrated in the same
        pass.
        """
        n_settle = self._orbit_settle_steps() // self._substeps
        self._t_internal_index -= n_settle * self._substeps
        self._turns = self._wrap(turns - n_settle * self._samples_turns())
        self._state = self._rest_state()
        self._band = BandLimitedStream(self._band.kernel, channels=2)
        return self._produce(n_settle + n)[0][n_settle:]

    def _rest_state(self) -> np.ndarray:
        """Static equilibrium at the current angle, speed and torques (a start from rest)."""
        theta0 = self._turns * self._pitch
        omega = self._rpm.target * math.pi / 30.0
        k0 = float(self._stiffness.evaluate(theta0))
        e0 = sum(float(p.displacement(np.array([theta0]), np.array([omega]))[0][0])
                 for p in self._excitations)
        f0 = self._model.static_force(self._t_in.target, self._t_out.target)
        return self._model.static_state(k0, f0, e0)

    # -- internals -------------------------------------------------------------------------
    def _produce(self, n: int, *, discard: bool = False
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Next ``n`` output samples (a, angle, k_m) through the anti-alias filter."""
        need = n + self._band.lookahead - self._band.buffered
        if need > 0:
            a, th, k, t_ev, k_lo, k_hi, xs = self._advance(need)
            base = self._band.push(a, np.vstack([th, k]))
            if self._band.kernel is not None and t_ev.shape[0]:
                # Jumps of one kind (k_m before and after, log k to 1e-6) share their tables;
                # the two keys fit one int64 (|log k| 1e6 < 2^31).
                key_lo = np.round(np.log(k_lo) * 1e6).astype(np.int64)
                key_hi = np.round(np.log(k_hi) * 1e6).astype(np.int64)
                kinds, first, which = np.unique(key_lo * (1 << 32) + key_hi, return_index=True,
                                                return_inverse=True)
                for i in range(kinds.shape[0]):
                    sel = which == i
                    tables = self._jump_tables(float(k_lo[first[i]]), float(k_hi[first[i]]))
                    self._band.add_jumps(base + t_ev[sel], xs[sel], tables)
        out, side = self._band.pop(n)
        if discard:
            return np.empty(0), np.empty(0), np.empty(0)
        return out, side[0], side[1]

    def _t_now(self) -> float:
        return self._t_internal_index * self._h

    def _turns_per_step(self, rpm: float) -> float:
        """Pinion pitches turned per integration step at ``rpm`` (z rpm / (60 fs substeps))."""
        return rpm * self._teeth / (60.0 * self._fs * self._substeps)

    def _wrap(self, turns: float) -> float:
        """``turns`` less whole revolutions, in [0, z_p) pitches (exact: an integer is removed)."""
        return turns - self._teeth * math.floor(turns / self._teeth)

    def _check_step_angle(self, rpm: float) -> None:
        step_angle = rpm * math.pi / 30.0 * self._h
        gap = min(self._stiffness.double_end_rad,
                  self._stiffness.pitch_angle_rad - self._stiffness.double_end_rad)
        if step_angle > 0.25 * gap:
            msg = (f'rpm={rpm!r} turns the pinion {step_angle:.4g} rad per step; at most '
                   f'{0.25 * gap:.4g} rad are supported (raise fs_hz or substeps)')
            raise ModelConfigError(msg)

    def _tables_for(self, stiff: MeshStiffness) -> DiscreteTables:
        lo, hi = stiff.k_range
        current = getattr(self, '_tables', None)
        if current is not None and current.k0 <= 0.9 * lo and hi <= 0.9 * current.k_max:
            return current
        return build_tables(self._config.pair, self._h, lo, hi)

    def _maybe_switch(self, theta: np.ndarray) -> int:
        """Index of the first boundary where the pending stiffness may take over (or -1)."""
        if self._pending is None:
            return -1
        old = self._stiffness.evaluate(theta)
        new = self._pending.evaluate(theta)
        same = np.abs(old - new) <= 1e-9 * np.abs(old)
        hits = np.flatnonzero(same)
        return int(hits[0]) if len(hits) else -1

    def _advance(self, n_out: int) -> tuple[np.ndarray, ...]:
        """Integrate ``n_out`` samples.

        Returns (a, angle, k_m per sample; per stiffness jump its instant in samples from the
        first one, k_m before and after, augmented state).
        """
        s = self._substeps
        n = n_out * s
        if n == 0:
            e = np.empty(0)
            return e, e, e, e, e, e, np.empty((0, N_STATES + 3))
        h = self._h
        i0 = self._t_internal_index
        # Angle at the step boundaries, in pitches: at constant speed the start plus the step
        # count times the per-step increment; on a ramp the start plus the running sum of the
        # increments omega h / pitch.
        if self._rpm.constant:
            omega_nom = None
            turns_b = np.arange(n + 1, dtype=float)
            turns_b *= self._turns_per_step(self._rpm.target)
        else:
            t_mid = (i0 + np.arange(n)) * h + 0.5 * h  # step midpoints
            omega_nom = self._rpm.at(t_mid) * (math.pi / 30.0)
            turns_b = np.empty(n + 1)
            turns_b[0] = 0.0
            np.multiply(omega_nom, h / self._pitch, out=turns_b[1:])
            np.cumsum(turns_b, out=turns_b)
        turns_b += self._turns
        # The running angle goes on from the nominal end (the ripple is a function of it, not
        # a part of it: added to it, each chunk's end would move the angle on by the ripple
        # there, and the output would depend on the chunking).
        turns_end = float(turns_b[-1])
        ripple = self._add_ripple(turns_b)
        theta_b = turns_b * self._pitch
        omega_b = np.empty(n + 1)  # speed over each step (the last one repeated at the end)
        if ripple > 0.0:
            np.divide(np.diff(theta_b), h, out=omega_b[:-1])
            omega_b[-1] = omega_b[-2]
        elif omega_nom is None:
            omega_b.fill(self._rpm.target * (math.pi / 30.0))
        else:
            omega_b[:-1] = omega_nom
            omega_b[-1] = omega_nom[-1]

        switch = self._maybe_switch(theta_b[:-1])
        if switch >= 0:
            self._steady_from = max(self._steady_from,
                                    i0 + switch + self._orbit_settle_steps())
        if switch == 0:
            assert self._pending is not None
            self._stiffness, self._pending = self._pending, None
        elif switch > 0:
            # Run up to the switch point with the old stiffness, then continue.
            first = self._advance_block(turns_b[:switch + 1], omega_b[:switch + 1], i0)
            assert self._pending is not None
            self._stiffness, self._pending = self._pending, None
            second = self._advance_block(turns_b[switch:], omega_b[switch:], i0 + switch)
            shifted = (*second[:3], second[3] + switch, *second[4:])
            parts = [np.concatenate([x, y]) for x, y in zip(first, shifted, strict=True)]
            return self._finish(*parts, turns_end=turns_end, n=n)
        return self._finish(*self._advance_block(turns_b, omega_b, i0), turns_end=turns_end,
                            n=n)

    def _finish(self, a: np.ndarray, th: np.ndarray, k: np.ndarray, t_ev: np.ndarray,
                k_lo: np.ndarray, k_hi: np.ndarray, xs: np.ndarray, *, turns_end: float,
                n: int) -> tuple[np.ndarray, ...]:
        self._t_internal_index += n
        # Keep the angle small by whole revolutions only (no drift of the tooth phase).
        self._turns = self._wrap(turns_end)
        s = self._substeps
        # Jump instants from steps to output samples.
        return a[::s], th[::s], k[::s], t_ev / s, k_lo, k_hi, xs

    def _advance_block(self, turns_b: np.ndarray, omega_b: np.ndarray, first_step: int
                       ) -> tuple[np.ndarray, ...]:
        """Integrate the steps between the boundaries ``turns_b`` (pitches; speeds ``omega_b``).

        ``first_step`` is the internal index of the first step (its start is at
        ``first_step * h``).
        """
        theta_b = turns_b * self._pitch
        th_a = theta_b[:-1]
        # k_m over each step and the jumps inside the steps (MeshStiffness.step_values).
        sv = self._stiffness.step_values(turns_b, SPLIT_LEVELS)
        lo, hi = self._tables.k0, self._tables.k_max
        if (min(sv.k_a.min(), sv.k_b.min()) < lo or max(sv.k_a.max(), sv.k_b.max()) > hi):
            msg = 'mesh stiffness left the range of the discretisation tables'
            raise ModelError(msg)
        parts = self._excitations
        if not parts:
            e = np.zeros(len(theta_b))
            de = np.zeros(len(theta_b))
        else:
            e, de = parts[0].displacement(theta_b, omega_b)
            if len(parts) == 1:
                e = np.asarray(e, dtype=float)
                de = np.asarray(de, dtype=float)
            else:
                e = np.array(e, dtype=float)
                de = np.array(de, dtype=float)
                for part in parts[1:]:
                    ei, dei = part.displacement(theta_b, omega_b)
                    e += ei
                    de += dei
        f0 = self._step_force(first_step, th_a.shape[0])
        a, ev_states = integrate(self._tables, self._state, k_a=sv.k_a, k_b=sv.k_b,
                                 split=sv.split, e=e, f0=f0, k_s=sv.k_start,
                                 c_s=self._model.mesh_damping(sv.k_start), de_s=de[:-1],
                                 coef=self._coef, event_pos=sv.event_pos)
        if not np.all(np.isfinite(self._state)):
            msg = 'the integration diverged (non-finite state)'
            raise ModelError(msg)
        steps = np.flatnonzero(sv.event_pos >= 0)
        t_ev, k_lo, k_hi, xs = self._jumps(steps, sv.event_frac[steps],
                                           sv.event_pos[steps] / (1 << SPLIT_LEVELS),
                                           sv.event_turns[steps] * self._pitch, ev_states, e,
                                           de, f0)
        return a, th_a, sv.k_start, t_ev, k_lo, k_hi, xs

    def _step_force(self, first_step: int, n: int) -> np.ndarray:
        """F_0 over ``n`` steps from ``first_step`` on (torques at the step midpoints), N."""
        fm = self._model.static_force(1.0, 0.0)
        fl = self._model.static_force(0.0, 1.0)
        if self._t_in.constant and self._t_out.constant:
            return np.full(n, fm * self._t_in.target + fl * self._t_out.target)
        t_b = (first_step + np.arange(n + 1)) * self._h
        t_mid = 0.5 * (t_b[:-1] + t_b[1:])
        return fm * self._t_in.at(t_mid) + fl * self._t_out.at(t_mid)

    def _jumps(self, steps: np.ndarray, frac: np.ndarray, pos: np.ndarray, angle: np.ndarray,
               states: np.ndarray, e: np.ndarray, de: np.ndarray, f0: np.ndarray
               ) -> tuple[np.ndarray, ...]:
        """Instants (in steps), stiffness before/after and augmented state x at each jump."""
        if steps.shape[0] == 0:
            empty = np.empty(0)
            return empty, empty, empty, np.empty((0, N_STATES + 3))
        stiff = self._stiffness
        # frac is exactly 0 where the sample at the step start holds the value after the jump
        # (MeshStiffness.step_values decides that with the same rule as the output's k).
        t_ev = steps + frac
        k_lo = stiff.evaluate(angle, after_event=False)
        k_hi = stiff.evaluate(angle, after_event=True)
        xs = np.empty((steps.shape[0], N_STATES + 3))
        xs[:, :N_STATES] = states
        xs[:, N_STATES] = e[steps] + (e[steps + 1] - e[steps]) * pos  # first-order hold
        xs[:, N_STATES + 1] = de[steps] + (de[steps + 1] - de[steps]) * pos
        xs[:, N_STATES + 2] = f0[steps]
        return t_ev.astype(float), k_lo, k_hi, xs

    def _jump_tables(self, k_lo: float, k_hi: float) -> JumpTables:
        """Band-limiting tables for a jump k_lo -> k_hi (k rounded to 1e-6, cached)."""
        kernel = self._band.kernel
        assert kernel is not None
        return _jump_tables_cached(self._config.pair, self._config.anti_alias_cutoff_hz, self._fs,
                                   round(math.log(k_lo) * 1e6), round(math.log(k_hi) * 1e6))


@lru_cache(maxsize=128)
def _jump_tables_cached(pair: GearPairParams, cutoff_hz: float, fs_hz: float, key_lo: int,
                        key_hi: int) -> JumpTables:
    model = LinearGearModel.from_params(pair)
    kernel = anti_alias_kernel(cutoff_hz, fs_hz)
    return jump_tables(kernel, model.augmented(math.exp(key_lo * 1e-6)),
                       model.augmented(math.exp(key_hi * 1e-6)), 1.0 / fs_hz)


def simulate(config: SimConfig, *, progress: Callable[[int, int], None] | None = None,
             periodic_steady_state: bool = True) -> SimulationResult:
    """Simulate ``config.duration_s`` of steady operation after ``config.settle_s``.

    Parameters
    ----------
    config : SimConfig
        What to simulate.
    progress : callable, optional
        Called as ``progress(done, total)`` with the samples produced so far, after each
        chunk (the CLI draws its bar from it).
    periodic_steady_state : bool
        Read the output from the tabulated periodic steady state (:class:`Simulator`, the
        same samples as its stream); False integrates every sample.

    Returns
    -------
    SimulationResult
        a_py in m/s^2 at ``config.fs_hz``, with the angle and stiffness at every sample.
    """
    sim = Simulator(config, periodic_steady_state=periodic_steady_state)
    n_total = int(round(config.duration_s * config.fs_hz))
    chunk = 1 << 15
    # Filled chunk by chunk: a list of chunks joined at the end would copy every sample once
    # more (for minutes of signal, hundreds of MB written and faulted in again).
    a_py = np.empty(n_total)
    done = 0
    while done < n_total:
        n = min(chunk, n_total - done)
        a_py[done:done + n] = sim.step(n)
        done += n
        if progress is not None:
            progress(done, n_total)
    return SimulationResult(a_py=a_py, fs_hz=config.fs_hz, config=dataclasses.replace(config))


@lru_cache(maxsize=4)
def _orbit_cached(config: SimConfig) -> PeriodicOrbit:
    """The periodic steady state of ``config`` (its initial angle 0), from PHASES runs.

    Over one pitch when every tooth's stiffness curve is the same and nothing acts once per
    turn (the eccentricity, runout modulation and speed ripple extensions): the output of a
    healthy pair is then periodic with the mesh, as integrated, and its table z_p times shorter.
    Otherwise over one revolution.
    """
    sim = Simulator(config, periodic_steady_state=False)
    per_sample = sim._samples_turns()  # noqa: SLF001 - pitches per output sample
    ext = config.extensions
    curves = sim.mesh_stiffness.curves
    alike = bool(np.all(curves == curves[0]))
    once_per_turn = (ext.eccentricity_m, ext.runout_modulation, ext.speed_fluctuation)
    pitches = 1 if alike and not any(once_per_turn) else config.pair.pinion.teeth

    def run(initial_angle_rad: float, n: int) -> np.ndarray:
        # A fresh start at that angle (settled from rest), without building the model again.
        return sim._settle_into(initial_angle_rad / sim._pitch, n)  # noqa: SLF001

    # Period and angle per sample from the simulator's own per-sample pitches, the number
    # its running angle advances by (PeriodicOrbit.samples is handed the same).
    return tabulate_orbit(pitches / per_sample, pitches,
                          per_sample * sim._pitch, run)  # noqa: SLF001
