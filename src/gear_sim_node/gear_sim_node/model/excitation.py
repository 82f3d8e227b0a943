"""Mesh displacement excitations along the line of action, e(t) of Eq. 12.

Each part maps the pinion angle theta (rad) and speed omega (rad/s) to a displacement e (m)
and its rate de/dt (m/s); the simulator sums the parts and hands e to the integrator, which
only ever sees the sum. New effects (profile errors, pitch errors of single teeth, ...) are
new parts; nothing else changes.

The two standard parts are harmonics of the pinion angle, a sin(q theta + phi); over the step
boundaries of a run (angles that advance by much less than a radian of q theta per step) they
are evaluated by :func:`harmonic`, compiled, which advances sin/cos by the angle-addition
formula from step to step instead of calling them at every boundary.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from gear_sim_node.model.kernels import KERNELS
from gear_sim_node.model.params import SimConfig

__all__ = ['DisplacementExcitation', 'Eccentricity', 'TransmissionError', 'excitations_for',
           'harmonic']

def harmonic(theta_rad: np.ndarray, omega_rad_s: np.ndarray, order: float, phase_rad: float,
             amplitude_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Harmonic of the pinion angle: a sin(q theta + phi) and its rate a q omega cos(...).

    Parameters
    ----------
    theta_rad, omega_rad_s : numpy.ndarray
        Pinion angles (rad) and speeds (rad/s), broadcast together.
    order : float
        q, periods per pinion revolution.
    phase_rad : float
        phi, rad.
    amplitude_m : float
        a, m.

    Returns
    -------
    e, de : numpy.ndarray
        Displacement in m and its time derivative in m/s.

    Notes
    -----
    One-dimensional input (the step boundaries of a run) goes through the compiled
    recurrence: from one point to the next sin/cos turn by the angle-addition formula while
    q theta advances by at most 0.8 rad, restarted from sin/cos every 64 points and at any
    larger jump; it equals the direct formula to ~1e-15 of a. Other shapes are evaluated
    directly.
    """
    theta = np.asarray(theta_rad, dtype=np.float64)
    omega = np.asarray(omega_rad_s, dtype=np.float64)
    if theta.ndim != 1 or omega.shape != theta.shape:
        arg = order * theta + phase_rad
        return amplitude_m * np.sin(arg), amplitude_m * order * omega * np.cos(arg)
    e = np.empty(theta.shape[0])
    de = np.empty(theta.shape[0])
    KERNELS.harmonic_recurrence(np.ascontiguousarray(theta), np.ascontiguousarray(omega),
                                float(order), float(phase_rad), float(amplitude_m), e, de)
    return e, de


class DisplacementExcitation(Protocol):
    """A displacement along the line of action as a function of pinion angle and speed."""

    def displacement(self, theta_rad: np.ndarray, omega_rad_s: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
        """Return (e in m, de/dt in m/s) at the given angles and speeds."""
        ...


@dataclass(frozen=True)
class TransmissionError:
    """Short-period transmission error, Eq. 13: e = Delta f'_ic cos(a) sin(2 pi f_m t + phi).

    Written in the pinion angle (2 pi f_m t = z_p theta at steady speed), so that the mesh
    harmonic stays locked to the teeth when the speed changes.
    """

    amplitude_m: float
    pressure_angle_rad: float
    teeth: int
    phase_rad: float = 0.0

    def displacement(self, theta_rad: np.ndarray, omega_rad_s: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
        """Eq. 13 and its time derivative (:func:`harmonic` of order z_p)."""
        amp = self.amplitude_m * math.cos(self.pressure_angle_rad)
        return harmonic(theta_rad, omega_rad_s, self.teeth, self.phase_rad, amp)


@dataclass(frozen=True)
class Eccentricity:
    """Geometric eccentricity of the pinion: e = e_ecc sin(theta + phase), once per turn."""

    eccentricity_m: float
    phase_rad: float = 0.0

    def displacement(self, theta_rad: np.ndarray, omega_rad_s: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
        """Projection of the rotating eccentricity on the line of action (order 1)."""
        return harmonic(theta_rad, omega_rad_s, 1, self.phase_rad, self.eccentricity_m)


def excitations_for(config: SimConfig) -> list[DisplacementExcitation]:
    """The parts switched on by ``config`` (Eq. 13 always; extensions when non-zero)."""
    pair = config.pair
    parts: list[DisplacementExcitation] = []
    if pair.te_amplitude_m > 0.0:
        parts.append(TransmissionError(pair.te_amplitude_m, math.radians(pair.pressure_angle_deg),
                                       pair.pinion.teeth, pair.te_phase_rad))
    ext = config.extensions
    if ext.eccentricity_m > 0.0:
        parts.append(Eccentricity(ext.eccentricity_m, ext.eccentricity_phase_rad))
    if any(a > 0.0 for a in ext.te_harmonics_m):
        from gear_sim_node.model.effects_te_harmonics import TransmissionErrorHarmonics

        parts.append(TransmissionErrorHarmonics(ext.te_harmonics_m,
                                                math.radians(pair.pressure_angle_deg),
                                                pair.pinion.teeth, pair.te_phase_rad))
    if ext.runout_modulation > 0.0:
        from gear_sim_node.model.effects_runout_modulation import RunoutModulation

        parts.append(RunoutModulation(ext.runout_modulation,
                                      (pair.te_amplitude_m, *ext.te_harmonics_m),
                                      math.radians(pair.pressure_angle_deg), pair.pinion.teeth,
                                      pair.te_phase_rad, ext.eccentricity_phase_rad))
    return parts
