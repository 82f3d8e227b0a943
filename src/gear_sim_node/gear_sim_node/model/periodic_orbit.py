"""Periodic steady state of the gear pair at a constant operating point, tabulated once.

At constant speed and torque the model is a linear system whose coefficients (k_m, the
excitations) are functions of the pinion angle alone, with the period of one pinion
revolution (of one pitch when every tooth is alike and nothing acts once per turn); its
forced response settles (in ~10 ms, the slowest mode's decay) onto a periodic orbit, a
function F(theta) of the angle only. Every later output sample is F at that sample's angle:
the integration repeats the same period for as long as nothing changes.

:class:`PeriodicOrbit` holds F over one period, sampled ``phases`` times per output
sample: ``phases`` runs of the integrator itself (:class:`~.simulator.Simulator`, the same
steps, tables and anti-alias treatment), each started from rest with the pinion turned by
another fraction j / phases of a sample and settled, interleave into that grid. A sample at
any angle is then a four-point Lagrange interpolation on it (a revolution is not a whole
number of samples in general: the samples of successive revolutions fall on other phases).
This is the shooting idea for periodic steady states of periodically time-varying systems
(e.g. Aprille & Trick 1972), with the period integrated from rest instead of solved for,
since the transient has decayed to round-off within ``ORBIT_SETTLE_S`` (20 ms).

How close it is to integrating every sample: the integrator's own output depends slightly on
where the stiffness jumps and the pits' edges fall between samples (a step with a jump is split
at the nearest 2^-16 of a step; k_m over a step is a Simpson average, which the square-root
edges of a pit's chord (Eq. 8) do not follow exactly), so F sampled at other phases is not
exactly one smooth function. The interpolation lands within ~1e-5 (healthy) and 1-2e-4
(spalled) of the RMS of what the integrator gives at those phases, far inside the accuracy of
the integration itself (halving the step changes the output by ~0.5 %: docs/model.md).
``tests/gear_sim_node/test_model_periodic_orbit.py`` holds it to that at several speeds,
spalls and extensions; ``bench/bench_sim.py`` prints it beside the speed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gear_sim_node.model.kernels import KERNELS

__all__ = ['MAX_REVOLUTION_SAMPLES', 'PHASES', 'PeriodicOrbit', 'tabulate_orbit']

#: Grid points of F per output sample (runs of the integrator at other phases).
PHASES = 16
#: Samples tabulated beyond each end of the revolution (the interpolation reaches 1/4 past).
PAD = 4
#: Longest revolution tabulated, samples (2 s at 65,536 Hz, i.e. from 30 rpm up): PHASES
#: runs of it are integrated to build the table (16.8 MB at the limit).
MAX_REVOLUTION_SAMPLES = 1 << 17


@dataclass(frozen=True, eq=False)
class PeriodicOrbit:
    """The steady output over one pinion revolution, on a grid of ``phases`` points per sample.

    Attributes
    ----------
    table : numpy.ndarray
        Output (m/s^2, before the output stages) at positions ``q / phases - pad`` samples
        after the pinion's nominal angle 0, q = 0 .. len - 1.
    phases : int
        Grid points per sample.
    pad : int
        Samples tabulated before angle 0 (and beyond one period).
    period_samples : float
        One period in samples (not a whole number in general).
    period_pitches : int
        One period in pinion pitches: the teeth for a revolution, 1 for a pitch.
    """

    table: np.ndarray
    phases: int
    pad: int
    period_samples: float
    period_pitches: int

    def samples(self, turns: float, per_sample: float, n: int) -> np.ndarray:
        """Output at ``n`` successive samples, the first at nominal angle ``turns`` pitches.

        Parameters
        ----------
        turns : float
            Nominal pinion angle of the first sample in pitches (2 pi / teeth), >= 0.
        per_sample : float
            Pitches turned per sample (period_pitches / period_samples).
        n : int
            Number of samples.

        Returns
        -------
        numpy.ndarray
            (n,) float64, m/s^2.
        """
        if not math.isclose(self.period_pitches / per_sample, self.period_samples,
                            rel_tol=1e-12):
            msg = (f'per_sample={per_sample!r} pitches must turn the tabulated period of '
                   f'{self.period_pitches} pitches in {self.period_samples!r} samples')
            raise ValueError(msg)
        if not turns >= 0.0:
            msg = f'turns={turns!r} must be >= 0 pitches'
            raise ValueError(msg)
        out = np.empty(n)
        KERNELS.orbit_samples(self.table, self.phases, self.pad, self.period_pitches,
                              float(turns), float(per_sample), out)
        return out


def tabulate_orbit(period_samples: float, period_pitches: int, angle_per_sample_rad: float,
                   run: Callable[[float, int], np.ndarray], phases: int = PHASES,
                   pad: int = PAD) -> PeriodicOrbit:
    """Tabulate the periodic steady state from ``phases`` settled runs of the integrator.

    Parameters
    ----------
    period_samples : float
        One period in output samples.
    period_pitches : int
        One period in pinion pitches (the teeth for a revolution).
    angle_per_sample_rad : float
        Nominal pinion rotation per output sample, rad.
    run : callable
        ``run(initial_angle_rad, n)``: the first ``n`` output samples (m/s^2, no output
        stages) of a settled simulation whose first sample is at nominal angle
        ``initial_angle_rad``.
    phases, pad : int
        Grid points per sample and samples tabulated beyond the revolution's ends.

    Returns
    -------
    PeriodicOrbit
    """
    if not 1.0 < period_samples <= MAX_REVOLUTION_SAMPLES:
        msg = (f'period_samples={period_samples!r} must lie in (1, {MAX_REVOLUTION_SAMPLES}] '
               '(a revolution the table can hold)')
        raise ValueError(msg)
    length = math.ceil(period_samples) + 2 * pad + 1
    table = np.empty(length * phases)
    for j in range(phases):
        table[j::phases] = run((j / phases - pad) * angle_per_sample_rad, length)
    table.setflags(write=False)
    return PeriodicOrbit(table=table, phases=phases, pad=pad, period_samples=period_samples,
                         period_pitches=int(period_pitches))
