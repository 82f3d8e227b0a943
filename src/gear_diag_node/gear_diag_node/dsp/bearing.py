r"""Rolling-element bearing defect orders from the bearing geometry.

A localised defect on a race or a rolling element is struck at a rate fixed by the kinematics
of rolling without slip (Randall & Antoni 2011 [1]_, Eqs. 1-4; outer race fixed, inner race
turning with the shaft at :math:`f_r`):

.. math::

    \mathrm{BPFO} &= \frac{n f_r}{2}\left(1 - \frac{d}{D}\cos\phi\right) \\
    \mathrm{BPFI} &= \frac{n f_r}{2}\left(1 + \frac{d}{D}\cos\phi\right) \\
    \mathrm{FTF}  &= \frac{f_r}{2}\left(1 - \frac{d}{D}\cos\phi\right) \\
    \mathrm{BSF}  &= \frac{D f_r}{2 d}\left(1 - \left(\frac{d}{D}\cos\phi\right)^2\right)

with ``n`` rolling elements of diameter ``d`` on the pitch diameter ``D`` and contact angle
:math:`\phi`. The orders here are these frequencies divided by :math:`f_r`. In a running
bearing the elements slip: the measured lines lie 1-2 % off these values [1]_, which is why
the envelope-spectrum search (:mod:`.candidates`) allows a slip tolerance around each order.

A ball (roller) defect strikes both races once per spin revolution, so its envelope line is
at 2 BSF, usually modulated by the cage rate FTF [1]_; a BPFI family is modulated by the shaft
rate (the defect turns through the load zone once per revolution).

References
----------
.. [1] R. B. Randall, J. Antoni, "Rolling element bearing diagnostics - A tutorial",
   Mechanical Systems and Signal Processing 25(2), 485-520, 2011.

"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.families import FaultFamily, Shaft

__all__ = ['BearingGeometry', 'BearingOrders', 'bearing_orders', 'parse_bearing']

_KEYS = ('n', 'd', 'D', 'angle')


@dataclass(frozen=True)
class BearingGeometry:
    """Geometry of a rolling-element bearing.

    Attributes
    ----------
    n : int
        Number of rolling elements (3..200).
    d : float
        Rolling-element diameter, any length unit (the same as ``D``; only ``d / D`` matters).
    D : float
        Pitch diameter, same unit as ``d``; ``0 < d < D``.
    angle_deg : float
        Contact angle, degrees, in [0, 90) (0 for a deep-groove ball or a cylindrical roller
        bearing).
    shaft : {'pinion', 'gear'}
        Shaft carried by the inner race (its rate multiplies the orders).

    """

    n: int
    d: float
    D: float  # noqa: N815 - the tutorial's symbol
    angle_deg: float = 0.0
    shaft: Shaft = 'pinion'

    def __post_init__(self) -> None:
        if isinstance(self.n, bool) or int(self.n) != self.n or not 3 <= self.n <= 200:
            msg = f'bearing n={self.n!r} must be an integer count of rolling elements in 3..200'
            raise DiagnosisError(msg)
        for name in ('d', 'D'):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                msg = f'bearing {name}={v!r} must be a positive diameter'
                raise DiagnosisError(msg)
        if not self.d < self.D:
            msg = (f'bearing d={self.d!r} must be smaller than the pitch diameter '
                   f'D={self.D!r} (0 < d < D)')
            raise DiagnosisError(msg)
        if not (math.isfinite(self.angle_deg) and 0.0 <= self.angle_deg < 90.0):
            msg = f'bearing angle={self.angle_deg!r} must be a contact angle in [0, 90) degrees'
            raise DiagnosisError(msg)
        if self.shaft not in ('pinion', 'gear'):
            msg = f"bearing shaft={self.shaft!r} must be 'pinion' or 'gear'"
            raise DiagnosisError(msg)
        object.__setattr__(self, 'n', int(self.n))


@dataclass(frozen=True)
class BearingOrders:
    """Defect frequencies of a bearing as multiples of the shaft rate (orders).

    Attributes
    ----------
    bpfo, bpfi, bsf, ftf : float
        Ball-pass frequency of the outer race and inner race, ball spin frequency and
        fundamental train (cage) frequency, each divided by the shaft rate.
    shaft : {'pinion', 'gear'}
        The shaft whose rate they multiply.

    """

    bpfo: float
    bpfi: float
    bsf: float
    ftf: float
    shaft: Shaft = 'pinion'

    def families(self, prefix: str = '') -> tuple[FaultFamily, ...]:
        """Envelope families ``BPFO``, ``BPFI``, ``BSF``, ``FTF`` (names prefixed)."""
        return (FaultFamily(f'{prefix}BPFO', self.bpfo, self.shaft),
                FaultFamily(f'{prefix}BPFI', self.bpfi, self.shaft),
                FaultFamily(f'{prefix}BSF', self.bsf, self.shaft),
                FaultFamily(f'{prefix}FTF', self.ftf, self.shaft))


def bearing_orders(geometry: BearingGeometry) -> BearingOrders:
    """Defect orders of ``geometry`` (Randall & Antoni 2011, Eqs. 1-4; outer race fixed).

    Examples
    --------
    The MFPT test-rig bearing (8 rollers, d = 0.235 in, D = 1.245 in, contact angle 0):

    >>> o = bearing_orders(BearingGeometry(n=8, d=0.235, D=1.245))
    >>> round(o.bpfo, 4), round(o.bpfi, 4), round(o.bsf, 4), round(o.ftf, 4)
    (3.245, 4.755, 2.5546, 0.4056)

    """
    r = geometry.d / geometry.D * math.cos(math.radians(geometry.angle_deg))
    n = geometry.n
    return BearingOrders(bpfo=n / 2.0 * (1.0 - r), bpfi=n / 2.0 * (1.0 + r),
                         bsf=geometry.D / (2.0 * geometry.d) * (1.0 - r * r),
                         ftf=0.5 * (1.0 - r), shaft=geometry.shaft)


def parse_bearing(text: str) -> BearingGeometry:
    """Parse ``n=8,d=0.235,D=1.245,angle=0[,shaft=pinion]`` (angle in degrees, default 0).

    Examples
    --------
    >>> parse_bearing('n=8,d=0.235,D=1.245,angle=0')
    BearingGeometry(n=8, d=0.235, D=1.245, angle_deg=0.0, shaft='pinion')

    """
    values: dict[str, str] = {}
    for part in (p.strip() for p in str(text).split(',')):
        m = re.match(r'^(\w+)\s*=\s*(\S+)$', part)
        if not m or m.group(1) not in (*_KEYS, 'shaft'):
            msg = (f'bearing {text!r}: item {part!r} is not KEY=VALUE with KEY in '
                   f'n, d, D, angle, shaft (e.g. n=8,d=0.235,D=1.245,angle=0)')
            raise DiagnosisError(msg)
        values[m.group(1)] = m.group(2)
    missing = [k for k in ('n', 'd', 'D') if k not in values]
    if missing:
        msg = f'bearing {text!r} lacks {", ".join(missing)} (needs n, d and D)'
        raise DiagnosisError(msg)
    try:
        n = float(values['n'])
        d, big_d = float(values['d']), float(values['D'])
        angle = float(values.get('angle', '0'))
    except ValueError as exc:
        msg = f'bearing {text!r}: {exc}'
        raise DiagnosisError(msg) from None
    if n != int(n):
        msg = f'bearing n={values["n"]!r} must be an integer count of rolling elements in 3..200'
        raise DiagnosisError(msg)
    return BearingGeometry(n=int(n), d=d, D=big_d, angle_deg=angle,
                           shaft=values.get('shaft', 'pinion'))  # type: ignore[arg-type]
